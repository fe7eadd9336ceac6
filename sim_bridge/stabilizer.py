"""Double-support leg compliance: the foot force difference control of position-controlled humanoids.

A stiff position-controlled robot in double support is a closed kinematic chain: a millimetre of
error between the two legs decides how the weight is shared, not the dynamics. The walk needs the
split that the commanded COM motion requires, so each cycle the difference of the two vertical
sole forces is driven towards the one the point-mass dynamics ask for, by shortening one leg and
lengthening the other (Kajita et al., "Biped walking stabilization based on linear inverted
pendulum tracking", IROS 2010, Sec. III-C):

    dz' = K (dF_measured - dF_desired) - dz / T,   dF = F_z,left - F_z,right

with ``dF_desired`` from where the needed ZMP ``p = c - cddot / omega^2`` (world point-mass LIP of
the commanded COM, not the planner's own model) lies on the segment between the soles. The left
sole target is raised by ``dz / 2`` and the right lowered by as much. In single support the offset
decays with ``T / 4``. It changes no planned ZMP: it only lets the contact forces be the ones the
commanded motion needs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class ForceDifferenceControl:
    def __init__(self, gain_m_per_ns: float, time_constant_s: float, limit_m: float, dt: float) -> None:
        self.gain, self.tau, self.limit, self.dt = gain_m_per_ns, time_constant_s, limit_m, dt
        self.dz = 0.0

    def update(
        self,
        zmp_needed: FloatArray,
        sole_left: FloatArray,
        sole_right: FloatArray,
        fz_left: float,
        fz_right: float,
        double_support: bool,
    ) -> float:
        """One control period; returns the height offset dz (m): left sole +dz/2, right -dz/2."""
        if double_support:
            seg = sole_right[:2] - sole_left[:2]
            share_right = float(np.clip(np.dot(zmp_needed - sole_left[:2], seg) / np.dot(seg, seg), 0.0, 1.0))
            total = max(fz_left + fz_right, 1.0)
            desired = (1.0 - 2.0 * share_right) * total
            rate = self.gain * ((fz_left - fz_right) - desired) - self.dz / self.tau
        else:
            rate = -4.0 * self.dz / self.tau
        self.dz = float(np.clip(self.dz + self.dt * rate, -self.limit, self.limit))
        return self.dz

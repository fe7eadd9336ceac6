"""Contact-aware feet: the soles' heights follow their measured loads (Kajita et al. 2010, III.E).

The plan's swing follows the clock: its sole comes down to the floor's height at the planned
touch-down and leaves it at the planned lift-off. A floor that is not where the plan thinks (a step
down, a slope) leaves a landing foot short of it, carrying nothing while the plan has moved the
weight onto it; one that is higher loads it before its time; and at lift-off the trailing foot may
still carry load. Either way the measured ZMP leaves the commanded one.

Each cycle every sole's height target moves at the error of its measured normal force (ankle F/T
sensor) against its share of the feet's total that the commanded ZMP asks for, weighted by the share
it is not to carry, and leaks back to the plan's:

    z_i' = A (f_i - s_i (f_L + f_R)) (1 - s_i) - z_i / T       (m/s; A in m/(N s), T in s)

- a foot that carries more than its share is lifted, one that carries less is lowered: a landing
  foot that meets no floor at its touch-down keeps being lowered until it carries its share (a
  late contact), and one loaded early is lifted off the load it should not have yet;
- the weight ``1 - s_i`` lets the foot that is to carry the body stand still and the lighter one
  move: in single support the stance foot is never moved (only the swing foot, if it touches),
  and at the end of double support the trailing foot, its share gone to nothing, is lifted off
  its remaining load before its lift-off;
- ``T`` (``foot_force_leak_s``) brings the soles back to the plan's heights when the forces agree,
  so a floor lower or higher under one step is not carried into the next; each offset is bounded by
  ``foot_force_max_offset_m``.

Kajita et al. (IROS 2010, Sec. III.E, "foot force difference control") move both soles by half
of the difference error; lipm_walking_controller calls ``A`` its DFz admittance and the leak its
vertical drift compensation. Moving the stance foot in single support, as the symmetric form does,
shook the body at each touch-down here (measured: the stance foot's load jumped 220-650 N within
three cycles), hence the weight. Forces in N, heights in m, times in s.
"""

from __future__ import annotations

import math

from irf_gait_ros.config import Config
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.robot.dynamics import SoleTargets


class FootForceControl:
    """The soles' height offsets of the contact-aware feet, cycle by cycle."""

    def __init__(self, config: Config) -> None:
        control = config.control
        self.admittance_m_per_ns = control.foot_force_admittance_m_per_ns
        self.max_offset_m = control.foot_force_max_offset_m
        self.dt = config.mpc.control_period_s
        self.leak = math.exp(-self.dt / control.foot_force_leak_s)
        self.offsets_m = dict.fromkeys(SIDES, 0.0)  # each sole's height offset (m, + up)

    @property
    def enabled(self) -> bool:
        return self.admittance_m_per_ns > 0.0

    def reset(self) -> None:
        self.offsets_m = dict.fromkeys(SIDES, 0.0)

    def update(self, shares: dict[str, float], normal_forces_n: dict[str, float]) -> dict[str, float]:
        """One cycle from the feet's commanded load ``shares`` (0..1, summing to 1) and their
        measured normal forces (N): the new offsets (m, + up)."""
        forces = {side: max(normal_forces_n[side], 0.0) for side in SIDES}
        total = forces["left"] + forces["right"]
        bound = self.max_offset_m
        for side in SIDES:
            share = shares[side]
            rate = self.admittance_m_per_ns * (forces[side] - share * total) * (1.0 - share)
            offset = self.leak * self.offsets_m[side] + self.dt * rate
            self.offsets_m[side] = min(max(offset, -bound), bound)
        return self.offsets_m

    def carry(self, side: str, offset_m: float) -> None:
        """Add ``offset_m`` (m, + up) to a sole's offset, bounded: a sole target that jumped in the
        plan (a swing ended at its contact, ``touchdown.py``) stays where it was, and leaks to the
        plan's in ``foot_force_leak_s``."""
        bound = self.max_offset_m
        self.offsets_m[side] = min(max(self.offsets_m[side] + offset_m, -bound), bound)

    def soles(self, soles: SoleTargets) -> SoleTargets:
        """The sole targets raised (or lowered) by their offsets."""
        if not any(self.offsets_m.values()):
            return soles
        moved = {}
        for side, (position, yaw) in soles.items():
            offset = self.offsets_m[side]
            if offset != 0.0:
                position = position.copy()
                position[2] += offset
            moved[side] = (position, yaw)
        return moved

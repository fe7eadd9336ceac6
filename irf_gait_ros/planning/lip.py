"""The linear inverted pendulum (LIP) with a known ZMP shift, discretised exactly (Eqs 5-9, 11-12).

Per axis the state is ``s = (c, cdot, p)``: COM position (m), COM velocity (m/s) and ZMP (m); the
input is the ZMP velocity ``u = pdot`` (m/s). The lateral IRF axis feels the centrifugal shift
``d`` (m) of Eq 7 as a known disturbance, so Eq 6 reads

    cddot = omega^2 (c - (p + d)),   omega = sqrt(g / h_com)           (Eqs 6, 8; 1/s)
    sdot  = A s + B u + E d,  A = [[0, 1, 0], [omega^2, 0, -omega^2], [0, 0, 0]],
                              B = [0, 0, 1]^T,  E = [0, -omega^2, 0]^T  (Eq 9 with the shift kept apart)

``p`` is the real ZMP (the one the support polygon must contain); the pendulum behaves as if it were
at ``p + d``. For the forward axis and for the plain LIP, ``d = 0``. Over an interval of length ``h``
with ``u`` and ``d`` held constant, the exact discrete map is the matrix exponential of the
augmented system (scipy.linalg.expm) -- Eq 18's first-order recursion is replaced by it.

Divergent component (Eq 11 corrected, see the method notes): ``x_u = c + cdot / omega``; it obeys
``xdot_u = omega (x_u - p - d)`` (Eq 12), which the stability constraint of Eq 14 keeps bounded.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from irf_gait_ros.compiled import kernel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LipTransition:
    """Exact one-interval map ``s+ = Ad s + Bd u + Ed d`` for interval ``h`` (s)."""

    h: float
    Ad: FloatArray  # (3, 3)
    Bd: FloatArray  # (3,)
    Ed: FloatArray  # (3,)

    def __call__(self, state: FloatArray, u: float | FloatArray, d: float | FloatArray = 0.0) -> FloatArray:
        """Advance ``state`` (3,) or (3, k) by one interval (``u``, ``d`` scalars or (k,))."""
        u, d = np.broadcast_to(u, np.shape(state)[1:]), np.broadcast_to(d, np.shape(state)[1:])
        return self.Ad @ state + np.multiply.outer(self.Bd, u) + np.multiply.outer(self.Ed, d)

    def advance_rows(self, states: FloatArray, u: FloatArray, d: FloatArray) -> FloatArray:
        """Advance several axes at once: ``states`` (k, 3) rows ``(c, cdot, p)``, ``u`` and ``d`` (k,);
        a new (k, 3) array (the control cycle's form, compiled)."""
        out = np.empty_like(states, dtype=float)
        _advance_rows(np.ascontiguousarray(states, float), u, d, self.Ad, self.Bd, self.Ed, out)
        return out


@kernel("void(f8[:, ::1], f8[:], f8[:], f8[:, ::1], f8[::1], f8[::1], f8[:, ::1])")
def _advance_rows(
    states: FloatArray, u: FloatArray, d: FloatArray, Ad: FloatArray, Bd: FloatArray, Ed: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """``out[i] = Ad states[i] + Bd u[i] + Ed d[i]`` for each row ``i`` (``LipTransition.advance_rows``)."""
    for i in range(states.shape[0]):
        for j in range(3):
            out[i, j] = (
                Ad[j, 0] * states[i, 0]
                + Ad[j, 1] * states[i, 1]
                + Ad[j, 2] * states[i, 2]
                + Bd[j] * u[i]
                + Ed[j] * d[i]
            )


def continuous_matrices(omega: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, B, E)`` of Eq 9 with the Eq 7 shift as the separate input ``d`` (units: 1/s^2, -, 1/s^2)."""
    w2 = omega * omega
    A = np.array([[0.0, 1.0, 0.0], [w2, 0.0, -w2], [0.0, 0.0, 0.0]])
    B = np.array([0.0, 0.0, 1.0])
    E = np.array([0.0, -w2, 0.0])
    return A, B, E


@lru_cache(maxsize=64)
def discretize(omega: float, h: float) -> LipTransition:
    """Exact zero-order-hold discretisation over ``h`` seconds via the augmented matrix exponential.
    Made once per ``(omega, h)`` (a planner is built for every walk and change; the matrix
    exponential was most of its construction) and shared: read-only."""
    A, B, E = continuous_matrices(omega)
    M = np.zeros((5, 5))
    M[:3, :3], M[:3, 3], M[:3, 4] = A, B, E
    Phi = expm(M * h)
    return LipTransition(h, np.ascontiguousarray(Phi[:3, :3]), Phi[:3, 3].copy(), Phi[:3, 4].copy())


def divergent_component(com: FloatArray, com_vel: FloatArray, omega: float) -> FloatArray:
    """``x_u = c + cdot / omega`` (m): the unstable mode of Eq 11 (labels corrected)."""
    return np.asarray(com) + np.asarray(com_vel) / omega


def centrifugal_shift(forward_speed: FloatArray, kappa: FloatArray, omega: float) -> FloatArray:
    """Signed lateral ZMP shift ``d`` (m) of Eq 7 in the IRF, x pointing right.

    The inertial force ``m v^2 / r`` of Eq 4 points away from the turn centre. With ``kappa`` > 0 for
    a left turn (centre on the left, -x), ``cddot = omega^2 (c - p) + v^2 kappa`` =
    ``omega^2 (c - (p + d))`` with ``d = -v^2 kappa / omega^2``; ``|d| = v^2 / (omega^2 r) = v^2 h / (g r)``.
    So ``d`` points towards the centre: the pendulum acts as if its ZMP were there, and a COM that
    stays balanced over the walk sits that much closer to the centre than the real ZMP (Sec. 5).
    """
    v = np.asarray(forward_speed, float)
    return -v * v * np.asarray(kappa, float) / (omega * omega)

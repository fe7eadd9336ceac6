"""Inverse dynamics of the walk: the joint torques that carry the planned motion (Pinocchio RNEA).

A joint-impedance robot tracks its joint targets only as well as the feedforward torque matches the
load; the load of a walking biped is its weight, its accelerations and the ground's wrench on the
feet. This module gives that feedforward for one control cycle:

1. A reference wrench on each sole from the planned ZMP ``p`` and COM acceleration ``cddot`` (Eq 5,
   the LIP's ``cddot = omega^2 (c - p)``): the total force ``m (g + cddot)`` acts at ``p``; in double
   support it is split by where ``p`` lies between the soles, and each foot's share acts at the
   point of its sole nearest to ``p`` (m, N, world axes, moments about the sole centre).
2. The wrenches made consistent with the motion: the six floating-base rows of
   ``M(q) a + h(q, v) = S^T tau + sum_i J_i^T w_i`` have no actuator, so the contact wrenches must
   supply them exactly. In single support that fixes the stance wrench; in double support the
   least change to the reference that satisfies them is taken. A wrench the LIP would give but the
   whole body does not need (the swing leg's own momentum, the off-COM trunk) would otherwise be
   pushed into the joints as a tracking error.
3. ``tau`` from the actuated rows.

Units: rad, rad/s, rad/s^2 for ``q, v, a`` (Pinocchio's floating-base convention); N m for ``tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel

FloatArray = NDArray[np.float64]

SoleTargets = dict[str, tuple[FloatArray, float]]  # side -> (sole centre xyz, yaw)


@dataclass(frozen=True)
class FeedForward:
    torques: FloatArray  # (n_actuated,) N m, in the joint order given to InverseDynamics
    wrenches: dict[str, FloatArray]  # side -> [f (N), m (N m)] ground on sole, world axes, about the sole
    base_residual: float  # |floating-base rows| the contact wrenches could not supply (N, N m)


def support_shares(zmp: FloatArray, soles: SoleTargets, stance: str | None) -> dict[str, float]:
    """Share of the vertical load on each foot: all on ``stance``, or split along the sole segment."""
    if stance is not None:
        return {side: float(side == stance) for side in soles}
    (lx, ly), (rx, ry) = soles["left"][0][:2].tolist(), soles["right"][0][:2].tolist()
    zx, zy = np.asarray(zmp, float)[:2].tolist()
    sx, sy = rx - lx, ry - ly
    along = ((zx - lx) * sx + (zy - ly) * sy) / max(sx * sx + sy * sy, 1e-12)
    share_right = min(max(along, 0.0), 1.0)
    return {"left": 1.0 - share_right, "right": share_right}


def sole_points(
    zmp: FloatArray, soles: SoleTargets, shares: dict[str, float], sole_half_size_m: tuple[float, float]
) -> dict[str, FloatArray]:
    """Each foot's point nearest ``zmp`` on its sole, as an offset (world xy, m) from the sole centre:
    the ZMP's offset from the point of the sole segment it projects on (by ``shares``), clipped into
    the sole's half length and width."""
    zx, zy = np.asarray(zmp, float)[:2].tolist()
    (lx, ly), (rx, ry) = soles["left"][0][:2].tolist(), soles["right"][0][:2].tolist()
    share = shares["right"]
    dx, dy = zx - (lx + share * (rx - lx)), zy - (ly + share * (ry - ly))
    half_x, half_y = sole_half_size_m
    out = {}
    for side, (_, yaw) in soles.items():  # scalar arithmetic: the control cycle's hot path
        c, s = math.cos(yaw), math.sin(yaw)
        ax = min(max(c * dx + s * dy, -half_x), half_x)  # in the sole frame, clipped into the sole
        ay = min(max(-s * dx + c * dy, -half_y), half_y)
        out[side] = np.array([c * ax - s * ay, s * ax + c * ay])
    return out


def reference_wrenches(
    mass_kg: float,
    gravity_mps2: float,
    zmp: FloatArray,
    com_acc: FloatArray,
    soles: SoleTargets,
    shares: dict[str, float],
    sole_half_size_m: tuple[float, float],
) -> dict[str, FloatArray]:
    """Step 1 of the module docstring: each foot's share of ``m (g + cddot)``, at its point nearest p."""
    ax, ay = np.asarray(com_acc, float)[:2].tolist()
    points = sole_points(zmp, soles, shares, sole_half_size_m)
    out = {}
    for side, (centre, _) in soles.items():
        # from the sole centre to the point on the ground; the moment is arm x force
        (rx, ry), rz = points[side].tolist(), -float(centre[2])
        share = shares[side] * mass_kg
        fx, fy, fz = share * ax, share * ay, share * gravity_mps2
        out[side] = np.array([fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx])
    return out


@kernel("f8[::1](f8[:, :], f8[:])")
def solve_base_transpose(jacobian: FloatArray, wrench: FloatArray) -> FloatArray:
    """``x`` with ``J_b^T x = wrench`` for a sole Jacobian ``J`` (world-aligned, Pinocchio's
    free-flyer first): ``J_b = [[R, C], [0, R]]`` (``R`` the base rotation, ``C = -[r]x R`` with ``r``
    from the base to the sole), whose inverse transpose is ``[[R, 0], [C, R]]`` (``C^T R`` is skew
    and cancels). Closed form of the 6x6 solve, which the control cycle makes three times."""
    rotation, coupling = np.ascontiguousarray(jacobian[:3, :3]), np.ascontiguousarray(jacobian[:3, 3:6])
    force, moment = np.ascontiguousarray(wrench[:3]), np.ascontiguousarray(wrench[3:6])
    out = np.empty(6)
    out[:3] = rotation @ force
    out[3:] = rotation @ moment + coupling @ force
    return out


@kernel("Tuple((f8[:, ::1], f8))(f8[::1], f8[:, :, ::1], f8[:, ::1], b1[::1])")
def _consistent_wrenches(
    tau: FloatArray, jacobians: FloatArray, reference: FloatArray, loaded: NDArray[np.bool_]
) -> tuple[FloatArray, float]:
    """Step 2 of the module docstring, after the RNEA's ``tau`` (nv,): the loaded soles' wrenches
    (2, 6) nearest ``reference`` (2, 6) that supply the floating-base rows, and what of those rows
    they leave (N, N m); ``tau`` loses the wrenches' ``J^T w`` in place. ``jacobians`` (2, 6, nv):
    the soles' (SIDES order); ``loaded`` which feet carry a wrench."""
    wrenches = np.zeros((2, 6))
    rows = np.ascontiguousarray(tau[:6])
    count = int(loaded[0]) + int(loaded[1])
    if count == 0:
        return wrenches, math.sqrt(rows @ rows)
    sides = np.empty(count, np.intp)
    k = 0
    for side in range(2):
        if loaded[side]:
            sides[k] = side
            k += 1
    base_map = np.empty((6, 6 * count))  # (6, 6 k), full row rank
    w0 = np.empty(6 * count)
    for k in range(count):
        base_map[:, 6 * k : 6 * k + 6] = jacobians[sides[k], :, :6].T
        w0[6 * k : 6 * k + 6] = reference[sides[k]]
    # The least change of w0 that supplies the base rows: B^T (B B^T)^-1 (r), the minimum-norm
    # solution (what lstsq gives, without its SVD).
    missing = rows - base_map @ w0
    if count == 1:  # base_map = J_b^T of the stance sole
        w = w0 + solve_base_transpose(np.ascontiguousarray(jacobians[sides[0]]), missing)
    else:
        w = w0 + base_map.T @ np.linalg.solve(base_map @ base_map.T, missing)
    left = rows - base_map @ w
    for k in range(count):
        wrenches[sides[k]] = w[6 * k : 6 * k + 6]
        tau -= np.ascontiguousarray(jacobians[sides[k]].T) @ wrenches[sides[k]]
    return wrenches, math.sqrt(left @ left)


@kernel("f8[::1](f8[::1], f8[:, :, ::1], f8[::1], f8[:, ::1], i8[:, ::1], i8[:, ::1], i8)")
def _pelvis_torques(
    quaternion_xyzw: FloatArray, jacobians: FloatArray, shares: FloatArray, wrench_world: FloatArray,
    leg_columns: NDArray[np.intp], leg_v: NDArray[np.intp], actuated: int,
) -> FloatArray:  # fmt: skip
    """``InverseDynamics.pelvis_torques`` on arrays: ``wrench_world`` (2, 3) = force and moment
    (world), the base's unit quaternion, the soles' Jacobians (2, 6, nv), shares (2,) and the leg
    columns of the actuated torques (2, 6) with their velocity indices (2, 6)."""
    x, y, z, w = quaternion_xyzw[0], quaternion_xyzw[1], quaternion_xyzw[2], quaternion_xyzw[3]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    rotation = np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )
    wrench = (wrench_world @ rotation).reshape(6)  # [force, moment] in the base frame
    tau = np.zeros(actuated)
    for side in range(2):
        if shares[side] > 0.0:
            sole = np.ascontiguousarray(jacobians[side])
            base = solve_base_transpose(sole, wrench)
            for j in range(leg_columns.shape[1]):
                column = np.ascontiguousarray(sole[:, leg_v[side, j]])
                tau[leg_columns[side, j]] = -shares[side] * (column @ base)
    return tau


class InverseDynamics:
    """Feedforward torques on a floating-base Pinocchio model with sole frames."""

    def __init__(self, model: pin.Model, sole_frames: dict[str, int], joint_names: list[str]) -> None:
        self.model = model
        self.data = model.createData()
        self.sole_frames = dict(sole_frames)
        self.v_index = np.array([model.joints[model.getJointId(n)].idx_v for n in joint_names])
        self.leg_columns = {
            side: np.array(
                [
                    i
                    for i, name in enumerate(joint_names)
                    if name.startswith(side) and any(k in name for k in ("hip", "knee", "ankle"))
                ]
            )
            for side in sole_frames
        }
        self.leg_v = {side: self.v_index[cols] for side, cols in self.leg_columns.items()}
        self.sides = tuple(sole_frames)  # the order of the stacked arrays below
        if len(self.sides) != 2:
            raise ValueError("InverseDynamics needs the two soles")
        self._leg_columns = np.stack([self.leg_columns[s] for s in self.sides]).astype(np.intp)
        self._leg_v = np.stack([self.leg_v[s] for s in self.sides]).astype(np.intp)
        self._jac_q: FloatArray | None = None
        self._jac_q_given: FloatArray | None = None  # the array last asked for (its copy above)
        self._jac: dict[str, FloatArray] = {}
        self._jac_stacked = np.zeros((2, 6, model.nv))  # the same, (side, 6, nv) in ``sides`` order

    def _jacobians(self, q: FloatArray) -> dict[str, FloatArray]:
        """Sole Jacobians (world-aligned) at ``q``; the last ones are reused for the same ``q``."""
        if self._jac_q is not None and (q is self._jac_q_given or np.array_equal(self._jac_q, q)):
            return self._jac
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k, side in enumerate(self.sides):
            self._jac_stacked[k] = pin.getFrameJacobian(self.model, self.data, self.sole_frames[side], world)
        self._jac = {side: self._jac_stacked[k] for k, side in enumerate(self.sides)}
        self._jac_q, self._jac_q_given = np.array(q, copy=True), q
        return self._jac

    def feedforward(
        self, q: FloatArray, v: FloatArray, a: FloatArray, reference: dict[str, FloatArray]
    ) -> FeedForward:
        """Steps 2 and 3: wrenches consistent with ``(q, v, a)`` near ``reference``, and the torques.

        Feet with a zero reference wrench (in the air) get none.
        """
        tau = pin.rnea(self.model, self.data, q, v, a).copy()
        self._jacobians(q)
        ref = np.stack([np.asarray(reference[s], float) for s in self.sides])
        loaded = ref.any(axis=1)
        wrenches, residual = _consistent_wrenches(tau, self._jac_stacked, ref, loaded)
        return FeedForward(tau[self.v_index], dict(zip(self.sides, wrenches, strict=True)), float(residual))

    def pelvis_torques(
        self, q: FloatArray, shares: dict[str, float], force: FloatArray, moment: FloatArray
    ) -> FloatArray:
        """Leg joint torques that put ``force`` (N) and ``moment`` (N m), world axes, on the pelvis
        through the feet on the ground, split between them by ``shares``.

        With a sole fixed, the pelvis twist (Pinocchio's free-flyer velocity, base frame) follows the
        leg's joints as ``v_base = -J_b^-1 J_leg qdot`` (``J`` the sole Jacobian). So by virtual work,
        ``tau = -J_leg^T J_b^-T W`` with ``W`` the pelvis wrench in the base frame.
        """
        self._jacobians(q)
        wrench = np.empty((2, 3))
        wrench[0], wrench[1] = force, moment
        share = np.array([float(shares.get(s, 0.0)) for s in self.sides])
        return _pelvis_torques(
            np.ascontiguousarray(q[3:7]), self._jac_stacked, share, wrench, self._leg_columns, self._leg_v,
            len(self.v_index),
        )  # fmt: skip

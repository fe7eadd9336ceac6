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
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel

FloatArray = NDArray[np.float64]

SoleTargets = dict[str, tuple[FloatArray, float]]  # side -> (sole centre xyz, yaw)


class FeedForward(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    torques: FloatArray  # (n_actuated,) N m, in the joint order given to InverseDynamics
    wrenches: dict[str, FloatArray]  # side -> [f (N), m (N m)] ground on sole, world axes, about the sole
    base_residual: float  # |floating-base rows| the contact wrenches could not supply (N, N m)


_SIDES = ("left", "right")  # the rows of the arrays below (robot.description.SIDES)


@kernel("void(f8[:], f8[:], f8[:, ::1], f8[::1], i8, f8, f8, f8, f8, f8[::1], f8[:, ::1], f8[:, ::1])")
def sole_loads_into(
    zmp: FloatArray, com_acc: FloatArray, sole_xyz: FloatArray, sole_yaw: FloatArray, stance: int,
    half_x: float, half_y: float, mass_kg: float, gravity_mps2: float, shares: FloatArray,
    points: FloatArray, wrenches: FloatArray,
) -> None:  # fmt: skip
    """Step 1 of the module docstring on arrays (rows left, right), into ``shares`` (2,), ``points``
    (2, 2) and ``wrenches`` (2, 6): each foot's share of the load (all on ``stance``, 0 left or 1
    right; -1: split along the sole segment by where ``zmp`` projects on it), its point nearest the
    ZMP on its sole as an offset from the sole centre (world xy, m; the ZMP's offset from the point
    of the segment it projects on, clipped into the sole's ``half_x``, ``half_y``), and its share of
    ``m (g + cddot)`` acting there (N, N m about the sole centre)."""
    zx, zy = zmp[0], zmp[1]
    lx, ly, rx, ry = sole_xyz[0, 0], sole_xyz[0, 1], sole_xyz[1, 0], sole_xyz[1, 1]
    if stance >= 0:
        shares[0], shares[1] = (1.0, 0.0) if stance == 0 else (0.0, 1.0)
    else:
        sx, sy = rx - lx, ry - ly
        along = ((zx - lx) * sx + (zy - ly) * sy) / max(sx * sx + sy * sy, 1e-12)
        share_right = min(max(along, 0.0), 1.0)
        shares[0], shares[1] = 1.0 - share_right, share_right
    share = shares[1]
    dx, dy = zx - (lx + share * (rx - lx)), zy - (ly + share * (ry - ly))
    ax, ay = com_acc[0], com_acc[1]
    for side in range(2):
        c, n = math.cos(sole_yaw[side]), math.sin(sole_yaw[side])
        along_sole = min(max(c * dx + n * dy, -half_x), half_x)  # in the sole frame, clipped into it
        across_sole = min(max(-n * dx + c * dy, -half_y), half_y)
        px, py = c * along_sole - n * across_sole, n * along_sole + c * across_sole
        points[side, 0], points[side, 1] = px, py
        # from the sole centre to the point on the ground; the moment is arm x force
        pz = -sole_xyz[side, 2]
        load = shares[side] * mass_kg
        fx, fy, fz = load * ax, load * ay, load * gravity_mps2
        w = wrenches[side]
        w[0], w[1], w[2] = fx, fy, fz
        w[3], w[4], w[5] = py * fz - pz * fy, pz * fx - px * fz, px * fy - py * fx


STANCE_CODE = {None: -1, "left": 0, "right": 1}  # the kernels' ``stance``: double support, left, right


def sole_arrays(soles: SoleTargets) -> tuple[FloatArray, FloatArray]:
    """``soles`` {side: (centre xy or xyz, yaw)} as the kernels take them: centres (2, 3), z 0 when
    not given, and yaws (2,), rows left, right."""
    (p_left, yaw_left), (p_right, yaw_right) = soles["left"], soles["right"]
    xyz = np.zeros((2, 3))
    xyz[0, : len(p_left)], xyz[1, : len(p_right)] = p_left, p_right
    return xyz, np.array([float(yaw_left), float(yaw_right)])


class SoleLoads(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """``sole_loads``' result: rows left, right."""

    shares: FloatArray  # (2,) share of the vertical load
    points: FloatArray  # (2, 2) the point nearest the ZMP on each sole, from its centre (world xy, m)
    wrenches: FloatArray  # (2, 6) reference wrench [f, m] on each sole (N, N m, world, about the sole)

    def share_of(self) -> dict[str, float]:
        return {"left": float(self.shares[0]), "right": float(self.shares[1])}


def sole_loads(
    zmp: FloatArray,
    soles: SoleTargets,
    stance: str | None,
    sole_half_size_m: tuple[float, float],
    mass_kg: float = 0.0,
    gravity_mps2: float = 0.0,
    com_acc: FloatArray | None = None,
) -> SoleLoads:
    """Step 1 of the module docstring (``sole_loads_into``) for ``soles`` {side: (centre xyz, yaw)}: the
    shares, the points nearest ``zmp`` and, with the mass and gravity, the reference wrenches of the
    COM acceleration ``com_acc`` (xy, m/s^2; none: zero)."""
    xyz, yaws = sole_arrays(soles)
    shares, points, wrenches = np.empty(2), np.empty((2, 2)), np.empty((2, 6))
    sole_loads_into(
        np.asarray(zmp, float), np.zeros(2) if com_acc is None else np.asarray(com_acc, float), xyz,
        yaws, STANCE_CODE[stance],
        sole_half_size_m[0], sole_half_size_m[1], mass_kg, gravity_mps2, shares, points, wrenches,
    )  # fmt: skip
    return SoleLoads(shares, points, wrenches)


def support_shares(zmp: FloatArray, soles: SoleTargets, stance: str | None) -> dict[str, float]:
    """Share of the vertical load on each foot: all on ``stance``, or split along the sole segment."""
    return sole_loads(zmp, soles, stance, (0.0, 0.0)).share_of()


def reference_wrenches(
    mass_kg: float,
    gravity_mps2: float,
    zmp: FloatArray,
    com_acc: FloatArray,
    soles: SoleTargets,
    stance: str | None,
    sole_half_size_m: tuple[float, float],
) -> dict[str, FloatArray]:
    """Step 1 of the module docstring: each foot's share of ``m (g + cddot)``, at its point nearest
    p (``stance``: the foot carrying it all, None in double support)."""
    loads = sole_loads(zmp, soles, stance, sole_half_size_m, mass_kg, gravity_mps2, com_acc)
    return dict(zip(_SIDES, loads.wrenches, strict=True))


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


@kernel("f8(f8[::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1])")
def _consistent_wrenches(
    tau: FloatArray,
    jacobians: FloatArray,
    reference: FloatArray,
    wrenches: FloatArray,
) -> float:
    """Step 2 of the module docstring, after the RNEA's ``tau`` (nv,): the loaded soles' wrenches
    (2, 6) nearest ``reference`` (2, 6) that supply the floating-base rows, and what of those rows
    they leave (N, N m); ``tau`` loses the wrenches' ``J^T w`` in place. ``jacobians`` (2, 6, nv):
    the soles' (SIDES order); a foot whose reference is all zero is in the air (no wrench);
    ``wrenches`` is written."""
    wrenches[:] = 0.0
    rows = np.ascontiguousarray(tau[:6])
    loaded = (np.any(reference[0] != 0.0), np.any(reference[1] != 0.0))
    count = int(loaded[0]) + int(loaded[1])
    if count == 0:
        return math.sqrt(rows @ rows)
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
    return math.sqrt(left @ left)


@kernel("void(f8[::1], f8[:, :, ::1], f8[::1], f8[:, ::1], i8[:, ::1], i8[:, ::1], f8[::1])")
def _pelvis_torques(
    quaternion_xyzw: FloatArray, jacobians: FloatArray, shares: FloatArray, wrench_world: FloatArray,
    leg_columns: NDArray[np.intp], leg_v: NDArray[np.intp], tau: FloatArray,
) -> None:  # fmt: skip
    """``InverseDynamics.pelvis_torques`` on arrays: ``wrench_world`` (2, 3) = force and moment
    (world), the base's unit quaternion, the soles' Jacobians (2, 6, nv), shares (2,) and the leg
    columns of the actuated torques (2, 6) with their velocity indices (2, 6); into ``tau``."""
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
    tau[:] = 0.0
    for side in range(2):
        if shares[side] > 0.0:
            sole = np.ascontiguousarray(jacobians[side])
            base = solve_base_transpose(sole, wrench)
            for j in range(leg_columns.shape[1]):
                column = np.ascontiguousarray(sole[:, leg_v[side, j]])
                tau[leg_columns[side, j]] = -shares[side] * (column @ base)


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
        if set(sole_frames) != set(_SIDES):
            raise ValueError("InverseDynamics needs the two soles, left and right")
        self.sides = _SIDES  # the order of the stacked arrays below
        self._leg_columns = np.stack([self.leg_columns[s] for s in self.sides]).astype(np.intp)
        self._leg_v = np.stack([self.leg_v[s] for s in self.sides]).astype(np.intp)
        self._jac_q: FloatArray | None = None
        self._jac_q_given: FloatArray | None = None  # the array last asked for (its copy above)
        self._jac: dict[str, FloatArray] = {}
        self._jac_stacked = np.zeros((2, 6, model.nv))  # the same, (side, 6, nv) in ``sides`` order

    def _jacobians(self, q: FloatArray) -> dict[str, FloatArray]:
        """Sole Jacobians (world-aligned) at ``q``; the last ones are reused for the same ``q``."""
        if self._jac_q is not None and (q is self._jac_q_given or bool((self._jac_q == q).all())):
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
        self, q: FloatArray, v: FloatArray, a: FloatArray, reference: dict[str, FloatArray] | FloatArray
    ) -> FeedForward:
        """Steps 2 and 3: wrenches consistent with ``(q, v, a)`` near ``reference``, and the torques.

        Feet with a zero reference wrench (in the air) get none.
        """
        tau = pin.rnea(self.model, self.data, q, v, a).copy()
        self._jacobians(q)
        if isinstance(reference, np.ndarray):  # (2, 6), rows in ``sides`` order (``sole_loads``)
            ref = np.ascontiguousarray(reference, float)
        else:
            ref = np.stack([np.asarray(reference[s], float) for s in self.sides])
        wrenches = np.empty((2, 6))
        residual = _consistent_wrenches(tau, self._jac_stacked, ref, wrenches)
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
        tau = np.empty(len(self.v_index))
        _pelvis_torques(
            np.ascontiguousarray(q[3:7]),
            self._jac_stacked,
            share,
            wrench,
            self._leg_columns,
            self._leg_v,
            tau,
        )
        return tau

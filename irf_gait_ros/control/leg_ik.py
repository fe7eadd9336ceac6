"""Closed-form inverse kinematics of the two 6-DOF legs, and the whole-body IK the control cycle runs.

Each leg of the description is hip yaw (z), roll (x), pitch (y) about one point, a knee (y) a thigh
below it, and ankle pitch (y) then roll (x) about one point a shank below the knee; the sole frame
lies under the ankle. With the pelvis pose and the sole pose given, the six angles follow in closed
form (Kajita et al., "Introduction to Humanoid Robotics", Sec. 2.5, written here for this chain):

* ``D = R_foot^T (p_hip - p_ankle)``, the hip seen from the ankle in the foot frame (m);
* knee ``q4 = acos((|D|^2 - a^2 - b^2) / (2 a b))`` (``a``, ``b``: thigh and shank lengths, m);
* ankle roll ``q6 = atan2(D_y, D_z)``, ankle pitch ``q5 = atan2(-D_x, sign(D_z) |D_yz|) - beta`` with
  ``beta = atan2(a sin q4, a cos q4 + b)``;
* the hip's ``Rz(q1) Rx(q2) Ry(q3) = R_pelvis^T R_foot Rx(-q6) Ry(-(q4 + q5))``, read off its entries.

The whole-body problem of ``kinematics.WholeBodyIk`` (COM, pelvis orientation, both soles; waist,
arms and head at their nominal angles) then has three unknowns left, the pelvis position, which
sets the COM: a quasi-Newton iteration on it with the COM-to-pelvis Jacobian of the nominal stance,
warm-started from the last cycle's COM-to-pelvis offset, converges in two or three COM evaluations
(Pinocchio's ``centerOfMass``). ``WholeBodyIk`` stays the oracle of the tests, and the solver of the
standing pose it converges to.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.errors import ConfigError, InvalidRequestError
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import LEG_JOINTS, SIDES
from irf_gait_ros.robot.kinematics import IkResult, WholeBodyIk

FloatArray = NDArray[np.float64]

_AXES = {"hip_yaw": 2, "hip_roll": 0, "hip_pitch": 1, "knee": 1, "ankle_pitch": 1, "ankle_roll": 0}
_COM_TOL_M = 1e-7  # 0.1 um: ten times tighter than WholeBodyIk's tolerance, far below any servo's
_MAX_COM_ITERATIONS = 12


@kernel("b1(f8[:], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[:], i8[:, ::1])")
def _legs_closed_form(
    p_world_pelvis: FloatArray,
    r_world_pelvis: FloatArray,
    p_world_soles: FloatArray,
    r_world_feet: FloatArray,
    legs: FloatArray,
    limits: FloatArray,
    q: FloatArray,
    q_rows: NDArray[np.intp],
) -> bool:
    """Both legs in closed form (the module docstring), written into ``q`` at ``q_rows`` (2, 6), the
    pelvis position into ``q[:3]``; whether both are exact (False: out of reach or past a joint
    limit, the nearest angles clipped).

    Per leg ``s``: the sole at ``p_world_soles[s]`` (m) turned ``r_world_feet[s]``; ``legs[s]`` =
    hip offset in the pelvis (3), ankle-to-sole offset in the foot (3), thigh and shank (m);
    ``limits[s]`` = the six lower then the six upper joint limits (rad)."""
    exact = True
    r = r_world_pelvis
    q[:3] = p_world_pelvis
    for s in range(2):
        f, g, a, b = r_world_feet[s], legs[s], legs[s, 6], legs[s, 7]
        h = np.empty(3)  # hip minus ankle (world); the ankle is the sole centre minus R_foot sole
        for i in range(3):
            hip = p_world_pelvis[i] + r[i, 0] * g[0] + r[i, 1] * g[1] + r[i, 2] * g[2]
            h[i] = hip - p_world_soles[s, i] + f[i, 0] * g[3] + f[i, 1] * g[4] + f[i, 2] * g[5]
        dx = f[0, 0] * h[0] + f[1, 0] * h[1] + f[2, 0] * h[2]  # R_foot^T h
        dy = f[0, 1] * h[0] + f[1, 1] * h[1] + f[2, 1] * h[2]
        dz = f[0, 2] * h[0] + f[1, 2] * h[1] + f[2, 2] * h[2]
        cos_knee = (dx * dx + dy * dy + dz * dz - a * a - b * b) / (2.0 * a * b)
        exact = exact and -1.0 <= cos_knee <= 1.0
        knee = math.acos(min(max(cos_knee, -1.0), 1.0))
        roll = math.atan2(dy, dz)
        beta = math.atan2(a * math.sin(knee), a * math.cos(knee) + b)
        pitch = math.atan2(-dx, math.copysign(math.hypot(dy, dz), dz)) - beta
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(knee + pitch), math.sin(knee + pitch)
        # R_pelvis^T R_foot Rx(-roll) Ry(-(knee + pitch)): only the five entries the hip needs
        rel = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                rel[i, j] = r[0, i] * f[0, j] + r[1, i] * f[1, j] + r[2, i] * f[2, j]
        m01 = rel[0, 1] * cr - rel[0, 2] * sr
        m11 = rel[1, 1] * cr - rel[1, 2] * sr
        m21 = rel[2, 1] * cr - rel[2, 2] * sr
        m20 = rel[2, 0] * cp + rel[2, 1] * (sr * sp) + rel[2, 2] * (cr * sp)
        m22 = rel[2, 0] * -sp + rel[2, 1] * (sr * cp) + rel[2, 2] * (cr * cp)
        angles = (
            math.atan2(-m01, m11),
            math.atan2(m21, math.hypot(m01, m11)),
            math.atan2(-m20, m22),
            knee,
            pitch,
            roll,
        )
        for j in range(6):
            lo, hi = limits[s, j], limits[s, 6 + j]
            clipped = min(max(angles[j], lo), hi)
            exact = exact and clipped == angles[j]
            q[q_rows[s, j]] = clipped
    return exact


@kernel("b1(f8[:, ::1], f8[:], f8[:], f8[:, ::1], f8[:], f8)")
def _quasi_newton_step(
    inverse: FloatArray, com: FloatArray, reached: FloatArray, work: FloatArray, pelvis: FloatArray,
    tolerance_m: float,
) -> bool:  # fmt: skip
    """One step of the COM iteration, in place: Broyden's update of the inverse Jacobian
    ``inverse`` (3, 3) from the last step, then, unless the COM error is within ``tolerance_m``,
    the pelvis moved by the next step. ``work`` (3, 3): the last step (all zero before the
    first), the COM it reached, and this error (m). Returns whether the COM converged."""
    step, reached_last, error = work[0], work[1], work[2]
    if step[0] != 0.0 or step[1] != 0.0 or step[2] != 0.0:
        h_moved = inverse @ (reached - reached_last)
        denominator = step @ h_moved
        if abs(denominator) > 1e-18:
            inverse += np.outer(step - h_moved, step @ inverse) / denominator
    error[:] = com - reached
    if max(abs(error[0]), abs(error[1]), abs(error[2])) < tolerance_m:
        return True
    step[:] = inverse @ error
    reached_last[:] = reached
    pelvis += step
    return False


@kernel("void(f8[:], f8, f8[:], f8, f8[:, ::1], f8[:, :, ::1])")
def _sole_frames(
    p_left: FloatArray, yaw_left: float, p_right: FloatArray, yaw_right: float, positions: FloatArray,
    rotations: FloatArray,
) -> None:  # fmt: skip
    """The soles' positions (2, 3) and yaw rotations (2, 3, 3), in SIDES order, into the arrays given."""
    rotations[:] = 0.0
    positions[0], positions[1] = p_left, p_right
    for s, yaw in enumerate((yaw_left, yaw_right)):
        c, n = math.cos(yaw), math.sin(yaw)
        rotations[s, 0, 0], rotations[s, 0, 1], rotations[s, 1, 0], rotations[s, 1, 1] = c, -n, n, c
        rotations[s, 2, 2] = 1.0


class LegGeometry:
    """The numbers of one leg, read from the Pinocchio model (m): hip offset in the pelvis frame,
    thigh and shank lengths, the sole frame below the ankle; ``ConfigError`` if the chain is not of
    the closed-form kind (axes as named, hip and ankle axes meeting in one point each)."""

    def __init__(self, model: pin.Model, side: str, sole_frame_id: int) -> None:
        ids = [model.getJointId(f"{side}_{j}") for j in LEG_JOINTS]
        offsets = [np.array(model.jointPlacements[i].translation) for i in ids]
        rotations = [np.array(model.jointPlacements[i].rotation) for i in ids]
        for i, name in zip(ids, LEG_JOINTS, strict=True):
            axis = np.zeros(3)
            axis[_AXES[name]] = 1.0
            shortname = model.joints[i].shortname()
            if not shortname.startswith("JointModelR") or shortname[-1].lower() != "xyz"[_AXES[name]]:
                raise ConfigError(f"{side}_{name}: the closed-form leg IK needs a revolute {axis} joint")
        if any(not np.allclose(r, np.eye(3)) for r in rotations):
            raise ConfigError(f"{side} leg: the closed-form IK needs joint frames parallel to the pelvis")
        if any(np.linalg.norm(offsets[k]) > 1e-12 for k in (1, 2, 5)):
            raise ConfigError(f"{side} leg: the hip (or ankle) axes must meet in one point")
        if any(np.linalg.norm(offsets[k][:2]) > 1e-12 for k in (3, 4)):
            raise ConfigError(f"{side} leg: the knee and ankle must lie straight below the hip")
        frame = model.frames[sole_frame_id]
        if frame.parentJoint != ids[5] or not np.allclose(frame.placement.rotation, np.eye(3)):
            raise ConfigError(f"{side} sole frame: must hang from the ankle roll joint, unrotated")
        self.hip = offsets[0]  # pelvis frame
        self.thigh = -float(offsets[3][2])
        self.shank = -float(offsets[4][2])
        self.sole = np.array(frame.placement.translation)  # ankle -> sole centre, foot frame
        self.q_lower = model.lowerPositionLimit[[model.joints[i].idx_q for i in ids]]
        self.q_upper = model.upperPositionLimit[[model.joints[i].idx_q for i in ids]]
        # The kernel's row: hip offset, sole offset, thigh, shank; and the limits, lower then upper.
        self.row = np.concatenate([self.hip, self.sole, [self.thigh, self.shank]])
        self.limits = np.concatenate([self.q_lower, self.q_upper])


def _yaw_rotation(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class AnalyticIk:
    """The whole-body IK of ``WholeBodyIk`` (same targets, same result) with the legs in closed form."""

    def __init__(self, oracle: WholeBodyIk, com_tolerance_m: float = _COM_TOL_M) -> None:
        self.oracle = oracle
        self.com_tolerance_m = com_tolerance_m
        self.model = oracle.model
        self.data = self.model.createData()
        self.sole_ids = oracle.sole_ids
        self.q_index = oracle.q_index
        self.legs = {s: LegGeometry(self.model, s, oracle.sole_ids[s]) for s in SIDES}
        self.leg_q = {
            s: np.array([self.model.joints[self.model.getJointId(f"{s}_{j}")].idx_q for j in LEG_JOINTS])
            for s in SIDES
        }
        # The legs' numbers, rows in SIDES order, for the compiled closed form.
        self._leg_rows = np.stack([self.legs[s].row for s in SIDES])
        self._leg_limits = np.stack([self.legs[s].limits for s in SIDES])
        self._leg_q_rows = np.stack([self.leg_q[s] for s in SIDES]).astype(np.intp)
        self._sole_targets = (np.zeros((2, 3)), np.zeros((2, 3, 3)))  # positions, rotations (SIDES)
        self.q = oracle.q_nominal.copy()
        self.q[2] = oracle.q[2]
        self._com_jacobian_inv = self._pelvis_to_com_inverse()
        # The last two solves' pelvis minus COM (world, m): the next is extrapolated from them.
        self._offsets: list[FloatArray] = []

    def _pelvis_to_com_inverse(self) -> FloatArray:
        """The inverse of d COM / d pelvis position with the soles held (finite differences about
        the nominal stance): the quasi-Newton step of the COM iteration."""
        q = self.oracle.q_nominal.copy()
        q[2] = self.oracle.q[2]
        targets = [self._sole_target(q, s) for s in SIDES]
        soles = (np.stack([p for p, _ in targets]), np.stack([r for _, r in targets]))
        base = q[:3].copy()
        step = 1e-4
        columns = []
        for axis in range(3):
            moved = []
            for sign in (1.0, -1.0):
                p = base.copy()
                p[axis] += sign * step
                moved.append(self._com_of(p, np.eye(3), soles)[0])
            columns.append((moved[0] - moved[1]) / (2.0 * step))
        return np.ascontiguousarray(np.linalg.inv(np.column_stack(columns)))

    def _sole_target(self, q: FloatArray, side: str) -> tuple[FloatArray, FloatArray]:
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.sole_ids[side]]
        return placement.translation.copy(), placement.rotation.copy()

    def _com_of(
        self, p_world_pelvis: FloatArray, r_world_pelvis: FloatArray, soles: tuple[FloatArray, FloatArray]
    ) -> tuple[FloatArray, bool]:
        """Legs in closed form for a pelvis at ``p_world_pelvis`` turned ``r_world_pelvis``, the soles
        at ``soles`` = (positions (2, 3), rotations (2, 3, 3)) in SIDES order; the COM (world, m) of
        that configuration (left in ``self.q``) and whether both legs reach exactly."""
        q = self.q
        exact = _legs_closed_form(
            p_world_pelvis, r_world_pelvis, soles[0], soles[1], self._leg_rows, self._leg_limits, q,
            self._leg_q_rows,
        )  # fmt: skip
        return pin.centerOfMass(self.model, self.data, q), exact

    def solve(
        self,
        com: FloatArray,
        yaw: float,
        soles: dict[str, tuple[FloatArray, float]],
        tilt: tuple[float, float] = (0.0, 0.0),
    ) -> IkResult:
        """Joint angles for COM ``com`` (3, world, m), pelvis yaw ``yaw`` (rad; ``tilt`` roll and
        pitch away from level) and soles {side: (xyz, yaw)}, as ``WholeBodyIk.solve``."""
        com = np.asarray(com, float)
        if not math.isfinite(com.sum()) or not math.isfinite(yaw):
            raise InvalidRequestError("IK target is not finite")
        if tilt[0] or tilt[1]:
            r_pelvis = np.ascontiguousarray(pin.rpy.rpyToMatrix(tilt[0], tilt[1], yaw))
            self.q[3:7] = quaternion_xyzw(r_pelvis)
        else:  # level (the walk): the quaternion (x, y, z, w) of a yaw, written out
            r_pelvis = _yaw_rotation(yaw)
            self.q[3:7] = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
        (p_left, yaw_left), (p_right, yaw_right) = soles["left"], soles["right"]
        targets = self._sole_targets  # this solve's, rewritten each solve
        _sole_frames(
            np.asarray(p_left, float), float(yaw_left), np.asarray(p_right, float), float(yaw_right), *targets
        )
        offsets = self._offsets
        if len(offsets) == 2:
            pelvis = com + 2.0 * offsets[1] - offsets[0]
        else:
            pelvis = com + (offsets[-1] if offsets else self.q[:3] - com)
        exact = True
        iterations = 0
        inverse = self._com_jacobian_inv  # updated in place
        work = np.zeros((3, 3))  # the last step, the COM it reached, the error (m)
        for iterations in range(1, _MAX_COM_ITERATIONS + 1):  # noqa: B007 - the count is reported
            reached, exact = self._com_of(pelvis, r_pelvis, targets)
            # Broyden's update of the inverse Jacobian from the step just taken (kept across
            # cycles: the stance changes slowly, so the next cycle starts from a good one).
            if _quasi_newton_step(inverse, com, reached, work, pelvis, self.com_tolerance_m):
                break
        error = work[2]
        q = self.q.copy()
        self._offsets = [*offsets[-1:], q[:3] - com]
        position_error = math.sqrt(float(error @ error))
        orientation_error = 0.0
        if not exact:  # a leg clipped: say how far its sole is from where it was asked
            pin.framesForwardKinematics(self.model, self.data, q)
            for side, p_sole, r_foot in zip(SIDES, *targets, strict=True):
                placement = self.data.oMf[self.sole_ids[side]]
                position_error = max(position_error, float(np.linalg.norm(placement.translation - p_sole)))
                turned = pin.log3(placement.rotation.T @ r_foot)
                orientation_error = max(orientation_error, float(np.linalg.norm(turned)))
        return IkResult(q[self.q_index], q, position_error, orientation_error, iterations)

    def restart(self) -> None:
        """Forget the warm start (a new stance, e.g. the walk re-anchored far from the last pose)."""
        self._offsets = []

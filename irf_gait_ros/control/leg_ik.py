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

from irf_gait_ros.errors import ConfigError, InvalidRequestError
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import LEG_JOINTS, SIDES
from irf_gait_ros.robot.kinematics import IkResult, WholeBodyIk

FloatArray = NDArray[np.float64]

_AXES = {"hip_yaw": 2, "hip_roll": 0, "hip_pitch": 1, "knee": 1, "ankle_pitch": 1, "ankle_roll": 0}
_COM_TOL_M = 1e-7  # 0.1 um: ten times tighter than WholeBodyIk's tolerance, far below any servo's
_MAX_COM_ITERATIONS = 12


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
        self.sole_list = self.sole.tolist()
        self.lower_list, self.upper_list = self.q_lower.tolist(), self.q_upper.tolist()
        self.hip_list = self.hip.tolist()

    def solve(
        self,
        p_world_hip: list[float],
        p_world_sole: list[float],
        r_world_foot: list[list[float]],
        r_pelvis_foot: list[list[float]],
    ) -> tuple[list[float], bool]:
        """The six angles (rad; hip yaw, roll, pitch, knee, ankle pitch, roll) that put the sole at
        ``p_world_sole`` (m) turned ``r_world_foot`` from a hip at ``p_world_hip`` (m), the foot
        turned ``r_pelvis_foot`` from the pelvis (rotations as nested lists, rows first); and
        whether they are exact (False: out of reach or past a joint limit: the nearest angles were
        clipped in).

        Plain float arithmetic: three-vectors in numpy cost more in call overhead than in work."""
        a, b = self.thigh, self.shank
        f = r_world_foot
        sx, sy, sz = self.sole_list
        # hip minus ankle (world), the ankle being the sole centre minus R_foot @ sole offset
        h = [p_world_hip[i] - p_world_sole[i] + f[i][0] * sx + f[i][1] * sy + f[i][2] * sz for i in range(3)]
        dx, dy, dz = (f[0][i] * h[0] + f[1][i] * h[1] + f[2][i] * h[2] for i in range(3))  # R_foot^T h
        cos_knee = (dx * dx + dy * dy + dz * dz - a * a - b * b) / (2.0 * a * b)
        exact = -1.0 <= cos_knee <= 1.0
        knee = math.acos(min(max(cos_knee, -1.0), 1.0))
        roll = math.atan2(dy, dz)
        beta = math.atan2(a * math.sin(knee), a * math.cos(knee) + b)
        pitch = math.atan2(-dx, math.copysign(math.hypot(dy, dz), dz)) - beta
        cr, sr = math.cos(roll), math.sin(roll)
        bent = knee + pitch
        cp, sp = math.cos(bent), math.sin(bent)
        undo = ((cp, 0.0, -sp), (sr * sp, cr, sr * cp), (cr * sp, -sr, cr * cp))  # Rx(-roll) Ry(-bent)
        rel = r_pelvis_foot  # times undo: only the five entries the angles need

        def entry(i: int, j: int) -> float:
            return rel[i][0] * undo[0][j] + rel[i][1] * undo[1][j] + rel[i][2] * undo[2][j]

        m01, m11, m21, m20, m22 = entry(0, 1), entry(1, 1), entry(2, 1), entry(2, 0), entry(2, 2)
        q = [
            math.atan2(-m01, m11),
            math.atan2(m21, math.hypot(m01, m11)),
            math.atan2(-m20, m22),
            knee,
            pitch,
            roll,
        ]
        clipped = [min(max(v, lo), hi) for v, lo, hi in zip(q, self.lower_list, self.upper_list, strict=True)]
        return clipped, exact and clipped == q


def _yaw_rotation(yaw: float) -> list[list[float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def _transpose_times(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    """``a^T b`` of two 3x3 rotations given as row lists."""
    return [[a[0][i] * b[0][j] + a[1][i] * b[1][j] + a[2][i] * b[2][j] for j in range(3)] for i in range(3)]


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
        level = np.eye(3).tolist()
        soles = self._leg_targets(level, {s: self._sole_target(q, s) for s in SIDES})
        base = q[:3].copy()
        step = 1e-4
        columns = []
        for axis in range(3):
            moved = []
            for sign in (1.0, -1.0):
                p = base.copy()
                p[axis] += sign * step
                moved.append(self._com_of(p, level, soles)[0])
            columns.append((moved[0] - moved[1]) / (2.0 * step))
        return np.linalg.inv(np.column_stack(columns))

    @staticmethod
    def _leg_targets(
        r_world_pelvis: list[list[float]], soles: dict[str, tuple[list, list]]
    ) -> dict[str, tuple]:
        """Each sole's (position, rotation, rotation from the pelvis) as lists, for ``_com_of``."""
        return {s: (p, r, _transpose_times(r_world_pelvis, r)) for s, (p, r) in soles.items()}

    def _sole_target(self, q: FloatArray, side: str) -> tuple[list[float], list[list[float]]]:
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.sole_ids[side]]
        return placement.translation.tolist(), placement.rotation.tolist()

    def _com_of(
        self, p_world_pelvis: FloatArray, r_world_pelvis: list[list[float]], soles: dict[str, tuple]
    ) -> tuple[FloatArray, bool]:
        """Legs in closed form for a pelvis at ``p_world_pelvis`` turned ``r_world_pelvis``, each
        sole at (position, rotation, rotation from the pelvis) as lists (``_leg_targets``); the COM
        (world, m) of that configuration (left in ``self.q``) and whether both legs reach exactly."""
        q = self.q
        q[:3] = p_world_pelvis
        exact = True
        pelvis, r = p_world_pelvis.tolist(), r_world_pelvis
        for side, (p_sole, r_foot, r_pelvis_foot) in soles.items():
            leg = self.legs[side]
            hx, hy, hz = leg.hip_list
            hip = [pelvis[i] + r[i][0] * hx + r[i][1] * hy + r[i][2] * hz for i in range(3)]
            angles, ok = leg.solve(hip, p_sole, r_foot, r_pelvis_foot)
            q[self.leg_q[side]] = angles
            exact = exact and ok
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
            rotation = pin.rpy.rpyToMatrix(tilt[0], tilt[1], yaw)
            r_pelvis, self.q[3:7] = rotation.tolist(), quaternion_xyzw(rotation)
        else:  # level (the walk): the quaternion (x, y, z, w) of a yaw, written out
            r_pelvis = _yaw_rotation(yaw)
            self.q[3:7] = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
        targets = {s: (np.asarray(p, float).tolist(), _yaw_rotation(float(y))) for s, (p, y) in soles.items()}
        offsets = self._offsets
        if len(offsets) == 2:
            pelvis = com + 2.0 * offsets[1] - offsets[0]
        else:
            pelvis = com + (offsets[-1] if offsets else self.q[:3] - com)
        error = np.full(3, np.inf)
        exact = True
        iterations = 0
        inverse = self._com_jacobian_inv
        reached_last = step = None
        legs = self._leg_targets(r_pelvis, targets)
        for iterations in range(1, _MAX_COM_ITERATIONS + 1):  # noqa: B007 - the count is reported
            reached, exact = self._com_of(pelvis, r_pelvis, legs)
            if step is not None:
                # Broyden's update of the inverse Jacobian from the step just taken (kept across
                # cycles: the stance changes slowly, so the next cycle starts from a good one).
                moved = reached - reached_last
                h_moved = inverse @ moved
                denominator = float(step @ h_moved)
                if abs(denominator) > 1e-18:
                    inverse = inverse + np.outer(step - h_moved, step @ inverse) / denominator
            error = com - reached
            ex, ey, ez = error.tolist()
            if max(abs(ex), abs(ey), abs(ez)) < self.com_tolerance_m:
                break
            step = inverse @ error
            reached_last = reached
            pelvis = pelvis + step
        self._com_jacobian_inv = inverse
        q = self.q.copy()
        self._offsets = [*offsets[-1:], q[:3] - com]
        position_error = float(np.linalg.norm(error))
        orientation_error = 0.0
        if not exact:  # a leg clipped: say how far its sole is from where it was asked
            pin.framesForwardKinematics(self.model, self.data, q)
            for side, (p_sole, r_foot) in targets.items():
                placement = self.data.oMf[self.sole_ids[side]]
                position_error = max(position_error, float(np.linalg.norm(placement.translation - p_sole)))
                turned = pin.log3(placement.rotation.T @ np.array(r_foot))
                orientation_error = max(orientation_error, float(np.linalg.norm(turned)))
        return IkResult(q[self.q_index].copy(), q, position_error, orientation_error, iterations)

    def restart(self) -> None:
        """Forget the warm start (a new stance, e.g. the walk re-anchored far from the last pose)."""
        self._offsets = []

"""Whole-body inverse kinematics with Pinocchio: COM, torso yaw and both soles -> joint angles.

Every control cycle the gait gives a COM position (world, at the COM height), the COM heading
``alpha`` (the torso follows it, Fig. 16: the body yaw equals the COM angle) and both sole poses. The
IK finds the floating-base configuration ``q`` that realises them: a damped Gauss-Newton iteration on
the stacked task errors (COM 3, left sole 6, right sole 6, pelvis orientation 3), with the waist,
arms and head held at a nominal posture by a small regularisation, warm-started from the last
solution so one or two iterations per 4 ms cycle suffice. Frame Jacobians, the COM Jacobian and the
SE(3) logarithms are Pinocchio's.

It is the robot description's own IK (Pinocchio, no controller): the controller's standing pose and
the simulator's default posture are one solve of it (``standing_command``), so a robot set down by
its hardware stands as the controller will first command it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.robot.description import NOMINAL_POSTURE, actuated_joint_names
from irf_gait_ros.robot.dynamics import InverseDynamics, reference_wrenches
from irf_gait_ros.robot.interface import JointCommand
from irf_gait_ros.robot.model import floating_base_model

FloatArray = NDArray[np.float64]

_POSTURE_WEIGHT = 1e-3
_DAMPING = 1e-6


class IkResult(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """Joint angles (actuated, in ``joint_names`` order), the base pose, and the residuals."""

    joints: FloatArray
    q: FloatArray  # full Pinocchio configuration (base xyz, base quaternion xyzw, joints)
    position_error_m: float  # worst of the COM and sole position errors
    orientation_error_rad: float  # worst of the sole and pelvis orientation errors
    iterations: int


def _yaw_rotation(yaw: float) -> FloatArray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class WholeBodyIk:
    """IK on a floating-base Pinocchio model (read only: the IK keeps its own data)."""

    def __init__(
        self,
        model: pin.Model,
        sole_ids: dict[str, int],
        joint_names: list[str],
        nominal: dict[str, float] | None = None,
    ) -> None:
        """``sole_ids``: side -> the model's frame at the centre of that sole."""
        self.model = model
        self.joint_names = list(joint_names)
        self.q_index = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in joint_names])
        self.sole_ids = dict(sole_ids)
        self.data = self.model.createData()
        self.base_id = self.model.getFrameId("pelvis")
        self.q_nominal = pin.neutral(self.model)
        for name, value in (nominal or {}).items():
            self.q_nominal[self.model.joints[self.model.getJointId(name)].idx_q] = value
        # Regularise only the joints no task drives (waist, arms, head) and nothing of the legs.
        self.posture = np.zeros(self.model.nv)
        for name in joint_names:
            if not any(k in name for k in ("hip", "knee", "ankle")):
                self.posture[self.model.joints[self.model.getJointId(name)].idx_v] = _POSTURE_WEIGHT
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self.q = self.q_nominal.copy()

    @property
    def mass_kg(self) -> float:
        return float(pin.computeTotalMass(self.model))

    def com(self, q: FloatArray) -> FloatArray:
        return np.array(pin.centerOfMass(self.model, self.data, q))

    def sole_pose(self, q: FloatArray, side: str) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.sole_ids[side]].copy()

    def solve(
        self,
        com: FloatArray,
        yaw: float,
        soles: dict[str, tuple[FloatArray, float]],
        q_start: FloatArray | None = None,
        max_iterations: int = 20,
        tol_m: float = 1e-6,
        tol_rad: float = 1e-5,
        tilt: tuple[float, float] = (0.0, 0.0),
    ) -> IkResult:
        """Joint angles for COM ``com`` (3, world), pelvis yaw ``yaw`` and soles {side: (xyz, yaw)}.

        ``tilt`` (roll, pitch, rad) tilts the pelvis target away from level (an attitude correction).
        """
        com = np.asarray(com, float)
        if not np.all(np.isfinite(com)) or not np.isfinite(yaw):
            raise InvalidRequestError("IK target is not finite")
        targets = {side: pin.SE3(_yaw_rotation(y), np.asarray(p, float)) for side, (p, y) in soles.items()}
        roll, pitch = tilt
        cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        tilt_rot = np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])  # Ry(p) Rx(r)
        base_rot = _yaw_rotation(yaw) @ tilt_rot
        q = (self.q if q_start is None else np.asarray(q_start, float)).copy()
        model, data = self.model, self.data
        pos_err = rot_err = np.inf
        it = 0
        for it in range(1, max_iterations + 1):  # noqa: B007 - the count is reported
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            rows, errors = [], []
            com_now = pin.centerOfMass(model, data, q, False)
            rows.append(pin.jacobianCenterOfMass(model, data, q, False))
            errors.append(com - com_now)
            pos_err, rot_err = float(np.linalg.norm(errors[0])), 0.0
            for side, target in targets.items():
                fid = self.sole_ids[side]
                current = data.oMf[fid]
                err = pin.log6(current.actInv(target)).vector  # in the sole frame
                rows.append(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL))
                errors.append(err)
                world_err = target.translation - current.translation
                pos_err = max(pos_err, float(np.linalg.norm(world_err)))
                rot_err = max(rot_err, float(np.linalg.norm(err[3:])))
            base = data.oMf[self.base_id]
            err_rot = pin.log3(base.rotation.T @ base_rot)
            rows.append(pin.getFrameJacobian(model, data, self.base_id, pin.ReferenceFrame.LOCAL)[3:])
            errors.append(err_rot)
            rot_err = max(rot_err, float(np.linalg.norm(err_rot)))
            if pos_err < tol_m and rot_err < tol_rad:
                break
            J, e = np.vstack(rows), np.concatenate(errors)
            posture_err = pin.difference(model, q, self.q_nominal) * self.posture
            H = J.T @ J + np.diag(self.posture + _DAMPING)
            dq = np.linalg.solve(H, J.T @ e + posture_err)
            q = pin.integrate(model, q, dq)
            q[7:] = np.clip(q[7:], self.lower[7:], self.upper[7:])
        self.q = q
        return IkResult(q[self.q_index].copy(), q.copy(), pos_err, rot_err, it)


def make_ik(config: Config) -> WholeBodyIk:
    """The IK of the robot description, starting near the nominal posture."""
    ik = WholeBodyIk(*floating_base_model(config), actuated_joint_names(), NOMINAL_POSTURE)
    ik.q[2] = config.robot.com_height_m - 0.05
    return ik


def standing_targets(config: Config) -> tuple[FloatArray, float, dict[str, tuple[FloatArray, float]]]:
    """The robot's default standstill: heading 0, the soles side by side ``robot.hip_width_m``
    apart about the origin, the COM over their middle at ``robot.com_height_m`` (m, rad, world).
    The walk session's standstill before its first walk is this one (a test checks it)."""
    half = config.robot.hip_width_m / 2
    soles = {"left": (np.array([0.0, half, 0.0]), 0.0), "right": (np.array([0.0, -half, 0.0]), 0.0)}
    return np.array([0.0, 0.0, config.robot.com_height_m]), 0.0, soles


def standing_command(config: Config) -> JointCommand:
    """The default standstill held still: its joint angles (the converged IK of ``standing_targets``,
    as ``WholeBodyController.stand`` solves it), no velocity, and
    the static torques that carry the robot's weight on both soles (``dynamics``: the weight split
    by where the COM stands between the feet, Eq 5 with no acceleration), N m. It is the
    controller's first standing command (a test checks it), which the simulator's hardware holds
    from its start until a controller commands."""
    com, yaw, soles = standing_targets(config)
    ik = make_ik(config)
    result = ik.solve(com, yaw, soles, max_iterations=100)
    robot, names = config.robot, actuated_joint_names()
    dynamics = InverseDynamics(ik.model, ik.sole_ids, names)
    half_size = (robot.foot_length_m / 2, robot.foot_width_m / 2)
    reference = reference_wrenches(
        robot.mass_kg, robot.gravity_mps2, com[:2], np.zeros(2), soles, None, half_size
    )
    still = np.zeros(ik.model.nv)
    torques = dynamics.feedforward(result.q, still, still, reference).torques
    return JointCommand(result.joints, still[dynamics.v_index], torques)

"""Gait setpoints to joint commands: whole-body IK, inverse-dynamics feedforward, pelvis attitude.

Shared by the in-process closed loop (`irf-gait sim`) and the planner node, so that both drive the
robot the same way. Each cycle gives the joint-impedance command the simulated hardware runs:
target angles and velocities (IK), and the feedforward torque (irf_gait_ros/dynamics.py) plus the
stance legs' pelvis attitude torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.dynamics import InverseDynamics, SoleTargets, reference_wrenches, support_shares
from irf_gait_ros.footsteps import SUPPORT_LEFT, SUPPORT_RIGHT
from irf_gait_ros.kinematics import IkResult, WholeBodyIk
from sim_bridge.robot_model import SIDES, actuated_joint_names, build_urdf, foot_link

FloatArray = NDArray[np.float64]

# Gauss-Newton iterations per 4 ms cycle, warm-started from the last cycle's solution: the targets
# move a few millimetres per cycle, so two leave residuals far below 1 mm and 0.01 rad (measured).
IK_ITERATIONS_PER_CYCLE = 2

# Standing posture the IK starts from: knees bent (the COM height needs it), arms slightly out.
NOMINAL_POSTURE = {
    "left_hip_pitch": -0.3,
    "right_hip_pitch": -0.3,
    "left_knee": 0.6,
    "right_knee": 0.6,
    "left_ankle_pitch": -0.3,
    "right_ankle_pitch": -0.3,
    "left_shoulder_roll": 0.15,
    "right_shoulder_roll": -0.15,
    "left_elbow": -0.4,
    "right_elbow": -0.4,
}


def make_ik(config: Config) -> WholeBodyIk:
    """The IK of the generated robot, starting near the standing posture."""
    soles = {s: (foot_link(s), config.sim.ankle_height_m) for s in SIDES}
    ik = WholeBodyIk(build_urdf(config), actuated_joint_names(), soles, NOMINAL_POSTURE)
    ik.q[2] = config.robot.com_height_m - 0.05
    return ik


@dataclass(frozen=True)
class JointCommand:
    """One joint-impedance command: tau = effort + K (position - q) + D (velocity - qdot)."""

    positions: FloatArray  # (23,) rad, actuated order
    velocities: FloatArray  # (23,) rad/s
    efforts: FloatArray  # (23,) N m feedforward
    ik: IkResult
    base_residual: float  # N, N m of the floating-base dynamics the contact wrenches could not supply


@dataclass(frozen=True)
class PelvisState:
    """What the pelvis IMU gives: orientation and angular velocity (world axes)."""

    rotation: FloatArray  # (3, 3)
    angular_velocity: FloatArray  # (3,) rad/s


@dataclass(frozen=True)
class PendingCommand:
    """A command without its attitude torque, which needs the newest IMU reading (see ``finish``)."""

    command: JointCommand
    shares: dict[str, float]
    yaw: float
    com_velocity: FloatArray  # (2,) planned COM velocity, world, m/s


def stance_side(support: int) -> str | None:
    """The side carrying the robot in single support (None in double support)."""
    return {SUPPORT_LEFT: "left", SUPPORT_RIGHT: "right"}.get(support)


def pelvis_from_imu(quaternion_xyzw: FloatArray, angular_velocity_body: FloatArray) -> PelvisState:
    """An IMU reading (orientation, body-frame rate as in sensor_msgs/Imu) as world-axes PelvisState."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    return PelvisState(rotation, rotation @ np.asarray(angular_velocity_body, float))


def _yaw_matrix(yaw: float) -> FloatArray:
    return pin.rpy.rpyToMatrix(0.0, 0.0, yaw)


class JointCommander:
    """COM, ZMP, torso yaw and sole targets -> the 23-joint impedance command, every control cycle."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.ik = make_ik(config)
        self.dynamics = InverseDynamics(self.ik.model, self.ik.sole_ids, actuated_joint_names())
        self.joint_names = actuated_joint_names()
        self.dt = config.mpc.control_period_s
        robot = config.robot
        self.sole_half_size = (robot.foot_length_m / 2, robot.foot_width_m / 2)
        self._q_last: FloatArray | None = None
        self._v_last = np.zeros(self.ik.model.nv)

    def stand(self, com: FloatArray, yaw: float, soles: SoleTargets) -> JointCommand:
        """A converged solve with the static feedforward (initial placement and standstills)."""
        result = self.ik.solve(np.asarray(com, float), yaw, soles, max_iterations=100)
        self._q_last, self._v_last = None, np.zeros(self.ik.model.nv)
        still = np.zeros(2)
        return self._prepare(result, np.asarray(com, float)[:2], still, soles, None, yaw, still).command

    def command(
        self,
        com: FloatArray,
        zmp: FloatArray,
        yaw: float,
        soles: SoleTargets,
        stance: str | None,
        pelvis: PelvisState | None = None,
        com_velocity: FloatArray | None = None,
        measured_com_velocity: FloatArray | None = None,
    ) -> JointCommand:
        """The command for one cycle: COM (3, world, m), planned ZMP (2, world, m), COM heading (rad),
        sole targets, the stance side (None in double support), the planned COM velocity (2, m/s),
        and the measured pelvis state and COM velocity (world, m/s)."""
        pending = self.prepare(com, zmp, yaw, soles, stance, com_velocity)
        return self.finish(pending, pelvis, measured_com_velocity)

    def prepare(
        self,
        com: FloatArray,
        zmp: FloatArray,
        yaw: float,
        soles: SoleTargets,
        stance: str | None,
        com_velocity: FloatArray | None = None,
    ) -> PendingCommand:
        """Everything of ``command`` that does not need the robot's state: IK and feedforward."""
        com = np.asarray(com, float)
        zmp = np.asarray(zmp, float)
        result = self.ik.solve(com, yaw, soles, max_iterations=IK_ITERATIONS_PER_CYCLE)
        com_acc = self.config.robot.omega**2 * (com[:2] - zmp)  # Eq 5 (LIP, world), m/s^2: the reference
        velocity = np.zeros(2) if com_velocity is None else np.asarray(com_velocity, float)[:2]
        return self._prepare(result, zmp, com_acc, soles, stance, yaw, velocity)

    def finish(
        self,
        pending: PendingCommand,
        pelvis: PelvisState | None,
        measured_com_velocity: FloatArray | None = None,
    ) -> JointCommand:
        """Add what needs the robot's newest state, as torques of the legs on the ground: a pelvis
        attitude moment from the IMU, and a horizontal force that damps the COM velocity's deviation
        from the plan (each left out without its measurement)."""
        if pelvis is None and measured_com_velocity is None:
            return pending.command
        sim = self.config.sim
        force, moment = np.zeros(3), np.zeros(3)
        if pelvis is not None:
            target = _yaw_matrix(pending.yaw)
            tilt = target @ pin.log3(target.T @ np.asarray(pelvis.rotation, float))
            rate = np.asarray(pelvis.angular_velocity, float)
            moment = -sim.attitude_stiffness_nm_per_rad * tilt - sim.attitude_damping_nms_per_rad * rate
        if measured_com_velocity is not None:
            error = np.asarray(measured_com_velocity, float)[:2] - pending.com_velocity
            force[:2] = -sim.com_damping_ns_per_m * error
        c = pending.command
        torques = self.dynamics.pelvis_torques(c.ik.q, pending.shares, force, moment)
        return JointCommand(c.positions, c.velocities, c.efforts + torques, c.ik, c.base_residual)

    def _prepare(
        self,
        result: IkResult,
        zmp: FloatArray,
        com_acc: FloatArray,
        soles: SoleTargets,
        stance: str | None,
        yaw: float,
        com_velocity: FloatArray,
    ) -> PendingCommand:
        model, q = self.ik.model, result.q
        # Velocities and accelerations of the IK's own trajectory, by finite differences.
        if self._q_last is None:
            v, a = np.zeros(model.nv), np.zeros(model.nv)
        else:
            v = pin.difference(model, self._q_last, q) / self.dt
            a = (v - self._v_last) / self.dt
        self._q_last, self._v_last = q.copy(), v
        robot = self.config.robot
        shares = support_shares(zmp, soles, stance)
        reference = reference_wrenches(
            robot.mass_kg, robot.gravity_mps2, zmp, com_acc, soles, shares, self.sole_half_size
        )
        ff = self.dynamics.feedforward(q, v, a, reference)
        command = JointCommand(result.joints, v[self.dynamics.v_index], ff.torques, result, ff.base_residual)
        return PendingCommand(command, shares, yaw, com_velocity)

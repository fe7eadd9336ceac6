"""Gait setpoints to joint commands: whole-body IK, inverse-dynamics feedforward, pelvis wrench.

The whole-body controller of the robot's own stack (used through ``GaitController`` by the CLI's
closed loop and by the planner node alike). Each cycle gives the joint-impedance command the
hardware runs: target angles and velocities (IK), and the feedforward torque (``dynamics.py``) plus
the stance legs' torques of a pelvis wrench (attitude from the IMU, COM velocity damping).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.control.dynamics import InverseDynamics, SoleTargets, reference_wrenches, support_shares
from irf_gait_ros.control.kinematics import IkResult, WholeBodyIk
from irf_gait_ros.robot.description import NOMINAL_POSTURE, actuated_joint_names, build_urdf
from irf_gait_ros.robot.interface import JointCommand, PelvisState
from irf_gait_ros.robot.model import sole_frames_of

FloatArray = NDArray[np.float64]


def make_ik(config: Config) -> WholeBodyIk:
    """The IK of the robot description, starting near the nominal posture."""
    ik = WholeBodyIk(build_urdf(config), actuated_joint_names(), sole_frames_of(config), NOMINAL_POSTURE)
    ik.q[2] = config.robot.com_height_m - 0.05
    return ik


@dataclass(frozen=True)
class WholeBodyCommand:
    """The joint command of one cycle, with what the controller knows about how it was made."""

    joints: JointCommand
    ik: IkResult
    base_residual: float  # N, N m of the floating-base dynamics the contact wrenches could not supply


@dataclass(frozen=True)
class PendingCommand:
    """A command without its pelvis wrench, which needs the newest IMU reading (see ``finish``)."""

    command: WholeBodyCommand
    shares: dict[str, float]
    yaw: float
    com_velocity: FloatArray  # (2,) planned COM velocity, world, m/s


def _yaw_matrix(yaw: float) -> FloatArray:
    return pin.rpy.rpyToMatrix(0.0, 0.0, yaw)


class WholeBodyController:
    """COM, ZMP, torso yaw and sole targets -> the 23-joint impedance command, every control cycle."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.ik = make_ik(config)
        self.dynamics = InverseDynamics(self.ik.model, self.ik.sole_ids, actuated_joint_names())
        self.joint_names = actuated_joint_names()
        self.dt = config.mpc.control_period_s
        self.ik_iterations = config.control.ik_iterations_per_cycle
        robot = config.robot
        self.sole_half_size = (robot.foot_length_m / 2, robot.foot_width_m / 2)
        self._q_last: FloatArray | None = None
        self._v_last = np.zeros(self.ik.model.nv)

    def stand(self, com: FloatArray, yaw: float, soles: SoleTargets) -> WholeBodyCommand:
        """A converged solve with the static feedforward (initial placement and standstills)."""
        result = self.ik.solve(np.asarray(com, float), yaw, soles, max_iterations=100)
        self._q_last, self._v_last = None, np.zeros(self.ik.model.nv)
        still = np.zeros(2)
        return self._prepare(result, np.asarray(com, float)[:2], still, soles, None, yaw, still).command

    def prepare(
        self,
        com: FloatArray,
        zmp: FloatArray,
        yaw: float,
        soles: SoleTargets,
        stance: str | None,
        com_velocity: FloatArray | None = None,
    ) -> PendingCommand:
        """Everything of a cycle's command that does not need the robot's state: IK and feedforward.

        COM (3, world, m), planned ZMP (2, world, m), COM heading (rad), sole targets, the stance side
        (None in double support) and the planned COM velocity (2, m/s)."""
        com = np.asarray(com, float)
        zmp = np.asarray(zmp, float)
        result = self.ik.solve(com, yaw, soles, max_iterations=self.ik_iterations)
        com_acc = self.config.robot.omega**2 * (com[:2] - zmp)  # Eq 5 (LIP, world), m/s^2: the reference
        velocity = np.zeros(2) if com_velocity is None else np.asarray(com_velocity, float)[:2]
        return self._prepare(result, zmp, com_acc, soles, stance, yaw, velocity)

    def finish(
        self,
        pending: PendingCommand,
        pelvis: PelvisState | None,
        measured_com_velocity: FloatArray | None = None,
        stabilizer_force: FloatArray | None = None,
    ) -> WholeBodyCommand:
        """Add what needs the robot's newest state, as torques of the legs on the ground: a pelvis
        attitude moment from the IMU, a horizontal force that damps the COM velocity's deviation
        from the plan, and the stabilizer's force (N, world xy; ``stabilizer.py``), each left out
        without its measurement."""
        if pelvis is None and measured_com_velocity is None and stabilizer_force is None:
            return pending.command
        gains = self.config.control
        force, moment = np.zeros(3), np.zeros(3)
        if pelvis is not None:
            target = _yaw_matrix(pending.yaw)
            tilt = target @ pin.log3(target.T @ np.asarray(pelvis.rotation, float))
            rate = np.asarray(pelvis.angular_velocity, float)
            moment = -gains.attitude_stiffness_nm_per_rad * tilt - gains.attitude_damping_nms_per_rad * rate
        if measured_com_velocity is not None:
            error = np.asarray(measured_com_velocity, float)[:2] - pending.com_velocity
            force[:2] = -gains.com_damping_ns_per_m * error
        if stabilizer_force is not None:
            force[:2] += np.asarray(stabilizer_force, float)[:2]
        c = pending.command
        torques = self.dynamics.pelvis_torques(c.ik.q, pending.shares, force, moment)
        joints = JointCommand(c.joints.positions, c.joints.velocities, c.joints.efforts + torques)
        return WholeBodyCommand(joints, c.ik, c.base_residual)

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
        joints = JointCommand(result.joints, v[self.dynamics.v_index], ff.torques)
        command = WholeBodyCommand(joints, result, ff.base_residual)
        return PendingCommand(command, shares, yaw, com_velocity)

"""Gait setpoints to joint commands: whole-body IK, inverse-dynamics feedforward, pelvis wrench.

The whole-body controller of the robot's own stack (used through ``GaitController`` by the CLI's
closed loop and by the planner node alike). Each cycle gives the joint-impedance command the
hardware runs: target angles and velocities (IK), and the feedforward torque (``dynamics.py``) plus
the stance legs' torques of a pelvis wrench (attitude from the IMU, COM velocity damping).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.config import Config
from irf_gait_ros.control.leg_ik import AnalyticIk
from irf_gait_ros.robot.description import SIDES, actuated_joint_names
from irf_gait_ros.robot.dynamics import (
    FeedForward,
    InverseDynamics,
    SoleTargets,
    sole_loads,
)
from irf_gait_ros.robot.interface import JointCommand, PelvisState
from irf_gait_ros.robot.kinematics import IkResult, make_ik
from irf_gait_ros.robot.limits import JointLimits

FloatArray = NDArray[np.float64]
_ZERO3 = np.zeros(3)  # an input not measured (read only)
MAX_ANKLE_OFFSET_RAD = 0.1  # the foot damping's reach: a CoP across the sole is a few hundredths


class WholeBodyCommand(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """The joint command of one cycle, with what the controller knows about how it was made."""

    joints: JointCommand
    ik: IkResult
    base_residual: float  # N, N m of the floating-base dynamics the contact wrenches could not supply


class PendingCommand(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """A command without its pelvis wrench, which needs the newest IMU reading (see ``finish``)."""

    command: WholeBodyCommand
    shares: dict[str, float]
    yaw: float
    com_velocity: FloatArray  # (2,) planned COM velocity, world, m/s


@kernel("f8[:, ::1](f8, f8[:, :])")
def _yawed_back(yaw: float, rotation: FloatArray) -> FloatArray:
    """``Rz(yaw)^T rotation``: an attitude seen from the heading ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty((3, 3))
    for j in range(3):
        out[0, j] = c * rotation[0, j] + s * rotation[1, j]
        out[1, j] = -s * rotation[0, j] + c * rotation[1, j]
        out[2, j] = rotation[2, j]
    return out


@kernel("void(f8, f8[:], f8[:], f8[:], f8[:], f8, f8, f8, f8[:, ::1])")
def _pelvis_wrench_world(
    yaw: float, tilt_local: FloatArray, rate: FloatArray, com_velocity_error: FloatArray,
    extra_force: FloatArray, stiffness: float, damping: float, com_damping: float, out: FloatArray,
) -> None:  # fmt: skip
    """The pelvis wrench (world; ``out`` rows force, moment): the attitude moment
    ``-K Rz(yaw) tilt_local - D rate`` (``tilt_local``: the IMU's tilt from the heading, log3, rad),
    the COM velocity damping ``-C error`` and ``extra_force`` (the stabilizer's), N and N m. Zero
    rows and gains stand for what is not measured."""
    c, s = math.cos(yaw), math.sin(yaw)
    tilt = (c * tilt_local[0] - s * tilt_local[1], s * tilt_local[0] + c * tilt_local[1], tilt_local[2])
    for i in range(3):
        out[1, i] = -stiffness * tilt[i] - damping * rate[i]
    out[0, 0] = -com_damping * com_velocity_error[0] + extra_force[0]
    out[0, 1] = -com_damping * com_velocity_error[1] + extra_force[1]
    out[0, 2] = 0.0


class WholeBodyController:
    """COM, ZMP, torso yaw and sole targets -> the 23-joint impedance command, every control cycle."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.ik = make_ik(config)
        # The cycle's IK: the legs in closed form (leg_ik.py), or the Gauss-Newton iterations.
        self.analytic_ik = AnalyticIk(self.ik) if config.control.ik_solver == "analytic" else None
        self.dynamics = InverseDynamics(self.ik.model, self.ik.sole_ids, actuated_joint_names())
        self.joint_names = actuated_joint_names()
        self.dt = config.mpc.control_period_s
        self.ik_iterations = config.control.ik_iterations_per_cycle
        robot = config.robot
        self.sole_half_size = (robot.foot_length_m / 2, robot.foot_width_m / 2)
        names = self.joint_names
        self.ankle_joints = {
            s: (names.index(f"{s}_ankle_pitch"), names.index(f"{s}_ankle_roll")) for s in SIDES
        }
        self.ankle_offsets = {s: np.zeros(2) for s in SIDES}  # foot damping: pitch, roll (rad)
        self._q_last: FloatArray | None = None
        self._v_last = np.zeros(self.ik.model.nv)
        self.limits = JointLimits.of(config)  # the description's: every command is saturated at them
        self.last_ik_s = self.last_feedforward_s = 0.0  # the last prepare()'s IK and feedforward, s

    @property
    def last_velocity(self) -> FloatArray:
        """The last command's velocity of the whole configuration (Pinocchio's nv, rad/s)."""
        return self._v_last

    def stand(self, com: FloatArray, yaw: float, soles: SoleTargets) -> WholeBodyCommand:
        """A converged solve with the static feedforward (initial placement and standstills)."""
        result = self.ik.solve(np.asarray(com, float), yaw, soles, max_iterations=100)
        if self.analytic_ik is not None:
            self.analytic_ik.restart()
        self._q_last, self._v_last = None, np.zeros(self.ik.model.nv)
        still = np.zeros(2)
        return self._prepare(
            result, np.asarray(com, float)[:2], still, soles, None, yaw, still, self.dt
        ).command

    def prepare(
        self,
        com: FloatArray,
        zmp: FloatArray,
        yaw: float,
        soles: SoleTargets,
        stance: str | None,
        com_velocity: FloatArray | None = None,
        elapsed_s: float | None = None,
    ) -> PendingCommand:
        """Everything of a cycle's command that does not need the robot's state: IK and feedforward.

        COM (3, world, m), planned ZMP (2, world, m), COM heading (rad), sole targets, the stance side
        (None in double support) and the planned COM velocity (2, m/s). ``elapsed_s`` is the time
        since the previous command (one control period unless periods were skipped), over which the
        IK's finite differences are taken."""
        start = time.perf_counter()
        com = np.asarray(com, float)
        zmp = np.asarray(zmp, float)
        if self.analytic_ik is not None:
            result = self.analytic_ik.solve(com, yaw, soles)
        else:
            result = self.ik.solve(com, yaw, soles, max_iterations=self.ik_iterations)
        solved = time.perf_counter()
        com_acc = self.config.robot.omega**2 * (com[:2] - zmp)  # Eq 5 (LIP, world), m/s^2: the reference
        velocity = np.zeros(2) if com_velocity is None else np.asarray(com_velocity, float)[:2]
        pending = self._prepare(result, zmp, com_acc, soles, stance, yaw, velocity, elapsed_s or self.dt)
        self.last_ik_s, self.last_feedforward_s = solved - start, time.perf_counter() - solved
        return pending

    def finish(
        self,
        pending: PendingCommand,
        pelvis: PelvisState | None,
        measured_com_velocity: FloatArray | None = None,
        stabilizer_force: FloatArray | None = None,
        cop_errors: dict[str, tuple[FloatArray, float]] | None = None,
    ) -> WholeBodyCommand:
        """Add what needs the robot's newest state, as torques of the legs on the ground: a pelvis
        attitude moment from the IMU, a horizontal force that damps the COM velocity's deviation
        from the plan, and the stabilizer's force (N, world xy; ``stabilizer.py``), each left out
        without its measurement; then the foot damping of the loaded feet's ``cop_errors``. The
        command is saturated at the joints' limits (the hardware refuses one past them)."""
        command = self._pelvis_wrench(pending, pelvis, measured_com_velocity, stabilizer_force)
        return self._saturated(self._foot_damping(command, cop_errors or {}))

    def release(self, command: WholeBodyCommand) -> WholeBodyCommand:
        """``command`` with the foot damping's offsets leaking away (standing, no CoP to follow)."""
        return self._saturated(self._foot_damping(command, {}))

    def _saturated(self, command: WholeBodyCommand) -> WholeBodyCommand:
        return WholeBodyCommand(self.limits.clamp(command.joints), command.ik, command.base_residual)

    def _foot_damping(
        self, command: WholeBodyCommand, cop_errors: dict[str, tuple[FloatArray, float]]
    ) -> WholeBodyCommand:
        """Each loaded foot's ankle angle moves at ``A`` times its CoP torque error (commanded minus
        measured CoP in the sole frame, times the normal force): +pitch (toes down) moves the CoP
        forward, +roll (about x) moves it to the right. Unloaded feet let the offset leak away."""
        gain, dt = self.config.control.foot_damping_rad_per_nms, self.dt
        if gain <= 0.0:
            return command
        leak = float(np.exp(-dt / self.config.control.foot_damping_leak_s))
        positions = command.joints.positions.copy()
        for side, (pitch, roll) in self.ankle_joints.items():
            offset = self.ankle_offsets[side]
            offset *= leak
            if side in cop_errors:
                error, fz = cop_errors[side]
                offset += dt * gain * fz * np.array([error[0], -error[1]])
                np.clip(offset, -MAX_ANKLE_OFFSET_RAD, MAX_ANKLE_OFFSET_RAD, out=offset)
            positions[pitch] += offset[0]
            positions[roll] += offset[1]
        joints = JointCommand(positions, command.joints.velocities, command.joints.efforts)
        return WholeBodyCommand(joints, command.ik, command.base_residual)

    def _pelvis_wrench(
        self,
        pending: PendingCommand,
        pelvis: PelvisState | None,
        measured_com_velocity: FloatArray | None,
        stabilizer_force: FloatArray | None,
    ) -> WholeBodyCommand:
        if pelvis is None and measured_com_velocity is None and stabilizer_force is None:
            return pending.command
        gains = self.config.control
        tilt, rate, error, extra = _ZERO3, _ZERO3, _ZERO3, _ZERO3
        if pelvis is not None:
            tilt = pin.log3(_yawed_back(pending.yaw, np.asarray(pelvis.rotation, float)))
            rate = np.asarray(pelvis.angular_velocity, float)
        if measured_com_velocity is not None:
            error = np.asarray(measured_com_velocity, float)[:2] - pending.com_velocity
        if stabilizer_force is not None:
            extra = np.asarray(stabilizer_force, float)
        wrench = np.empty((2, 3))  # force, moment (world)
        _pelvis_wrench_world(
            pending.yaw, tilt, rate, error, extra, gains.attitude_stiffness_nm_per_rad,
            gains.attitude_damping_nms_per_rad, gains.com_damping_ns_per_m, wrench,
        )  # fmt: skip
        c = pending.command
        torques = self.dynamics.pelvis_torques(c.ik.q, pending.shares, wrench[0], wrench[1])
        joints = JointCommand(c.joints.positions, c.joints.velocities, c.joints.efforts + torques)
        return WholeBodyCommand(joints, c.ik, c.base_residual)

    def planned_feedforward(
        self,
        q: FloatArray,
        v: FloatArray,
        a: FloatArray,
        zmp: FloatArray,
        com_acc: FloatArray,
        soles: SoleTargets,
        stance: str | None,
        dynamics: InverseDynamics | None = None,
    ) -> tuple[dict[str, float], FeedForward]:
        """The inverse dynamics of a planned motion: the feet's shares of the weight at the ZMP,
        their reference wrenches (the LIP's COM acceleration ``com_acc``, Eq 5) and the RNEA
        torques of ``(q, v, a)``. ``dynamics``: another solver's scratch data (the preview's)."""
        robot = self.config.robot
        loads = sole_loads(
            zmp, soles, stance, self.sole_half_size, robot.mass_kg, robot.gravity_mps2, com_acc
        )
        return loads.share_of(), (dynamics or self.dynamics).feedforward(q, v, a, loads.wrenches)

    def _prepare(
        self,
        result: IkResult,
        zmp: FloatArray,
        com_acc: FloatArray,
        soles: SoleTargets,
        stance: str | None,
        yaw: float,
        com_velocity: FloatArray,
        elapsed_s: float,
    ) -> PendingCommand:
        model, q = self.ik.model, result.q
        # Velocities and accelerations of the IK's own trajectory, by finite differences.
        if self._q_last is None:
            v, a = np.zeros(model.nv), np.zeros(model.nv)
        else:
            v = pin.difference(model, self._q_last, q) / elapsed_s
            a = (v - self._v_last) / elapsed_s
        self._q_last, self._v_last = q.copy(), v
        shares, ff = self.planned_feedforward(q, v, a, zmp, com_acc, soles, stance)
        joints = JointCommand(result.joints, v[self.dynamics.v_index], ff.torques)
        command = WholeBodyCommand(joints, result, ff.base_residual)
        return PendingCommand(command, shares, yaw, com_velocity)

"""What a simulated robot is, whatever its physics engine: the sample it returns each control period
(``SimSample``) and the parts every engine shares (``RobotSimulator``): the joint-impedance servos
held over a control period, the placement and settling, the push, the ground wrench from the F/T
sensors, and the hardware's readings with their noise. PyBullet (``simulation.SimulatedRobot``) and
MuJoCo (``mujoco_sim.MujocoRobot``) implement ``reset``, ``advance`` and ``read``; neither engine is
imported here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import SIDES, actuated_joint_names, describe_robot, is_leg_joint
from irf_gait_ros.robot.interface import ImuReading, JointCommand, PelvisState, SensorReadings
from irf_gait_ros.robot.placement import base_pose_on_floor
from sim_bridge.sensors import ground_wrench, to_sole_frame, zmp_from_wrenches

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SimSample:
    """What the simulated hardware returns after one control period."""

    t: float
    com: FloatArray  # (3,) world, m: mass-weighted link centres of mass ("estimated COM state")
    com_vel: FloatArray  # (3,) m/s
    base_pos: FloatArray  # (3,) pelvis origin
    base_yaw: float
    pelvis: PelvisState  # orientation and angular velocity, as the pelvis IMU gives them
    joint_pos: FloatArray  # (23,) rad
    joint_vel: FloatArray  # (23,) rad/s
    joint_torque: FloatArray  # (23,) N m applied by the joint servos (mean over the control period)
    wrench: dict[str, FloatArray]  # side -> ground wrench on the foot [f, m], world axes, about the sole
    wrench_sole: dict[str, FloatArray]  # the same in the sole's own axes (what the F/T sensor gives)
    sole: dict[str, FloatArray]  # side -> sole centre, world
    sole_rotation: dict[str, FloatArray]  # side -> (3, 3) sole orientation, world
    zmp: FloatArray | None  # force-sensor ZMP (x, y), world; None when no foot carries load
    cop_contact: FloatArray | None  # contact-point centre of pressure (x, y) from the simulator
    sensors: SensorReadings  # what the hardware measures (with noise when sim.sensor_noise is on)


class RobotSimulator:
    """What every physics engine's robot shares: the joint-impedance command held over a control
    period, the placement and settling, the push, and the hardware's readings with their noise.
    An engine implements ``reset``, ``advance`` and ``read`` (``SimulatedRobot``: PyBullet;
    ``mujoco_sim.MujocoRobot``: MuJoCo)."""

    def __init__(self, config: Config) -> None:
        self.config = config
        sim = config.sim
        self.dt = config.mpc.control_period_s
        self.substeps = sim.physics_substeps
        self.joint_names = actuated_joint_names()
        self.ankle_height = sim.ankle_height_m
        self.foot_mass = sim.foot_mass_kg
        self.gravity = np.array([0.0, 0.0, -config.robot.gravity_mps2])
        self.torque_limits = np.array(describe_robot(config).torque_limits())
        legs = np.array([is_leg_joint(n) for n in self.joint_names])
        self.stiffness = np.where(legs, sim.leg_stiffness_nm_per_rad, sim.upper_body_stiffness_nm_per_rad)
        self.damping = np.where(legs, sim.leg_damping_nms_per_rad, sim.upper_body_damping_nms_per_rad)
        self.t = 0.0
        self._foot_vel = {s: np.zeros(3) for s in SIDES}
        n = len(self.joint_names)
        self._targets, self._target_vel, self._effort = np.zeros(n), np.zeros(n), np.zeros(n)
        self._applied, self._torque_mean = np.zeros(n), np.zeros(n)
        self._sensor_mean: dict[str, FloatArray] = {}
        self._cop: FloatArray | None = None
        self._push: tuple[FloatArray, float, float] | None = None  # force (N, world), start, end (s)
        self._noise = np.random.default_rng(sim.noise_seed) if sim.sensor_noise else None
        # Each reading's noise deviation, in the order the readings take them (``_sensors``): one
        # draw of standard normals a period, scaled (the same numbers as a draw per reading).
        ft = [sim.ft_force_noise_n] * 3 + [sim.ft_moment_noise_nm] * 3
        joints = [sim.encoder_noise_rad, sim.joint_velocity_noise_radps, sim.joint_effort_noise_nm]
        imu = [sim.imu_orientation_noise_rad, sim.gyro_noise_radps, sim.accelerometer_noise_mps2]
        self._noise_scale = np.concatenate([np.repeat(joints, n), np.repeat(imu, 3), ft * len(SIDES)])
        self._imu_velocity: FloatArray | None = None  # the pelvis origin's velocity, last read

    def close(self) -> None:
        """Release the engine."""

    def reset(self, base_position: FloatArray, base_quaternion: FloatArray, stand: JointCommand) -> None:
        raise NotImplementedError

    def advance(self) -> SimSample:
        raise NotImplementedError

    def read(self) -> SimSample:
        raise NotImplementedError

    # ----- placement and commands -------------------------------------------------------------
    def place_and_settle(self, command: JointCommand) -> SimSample:
        """Place the robot in the posture of ``command``, soles on the floor about the origin, hold
        the command for ``sim.settle_s``, and start the clock at 0; returns the state then."""
        position, quaternion = base_pose_on_floor(self.config, command.positions)
        terrain = self.config.terrain
        if not terrain.flat:  # set down with the soles on the floor: tilted with it, onto any box
            tilt = np.array(terrain.floor_rotation())
            position = tilt @ position + np.array([0.0, 0.0, self._box_lift()])
            base = pin.XYZQUATToSE3(np.concatenate([np.zeros(3), quaternion])).rotation
            quaternion = quaternion_xyzw(tilt @ base)
        self.reset(position, quaternion, command)
        sample = self.read()
        for _ in range(round(self.config.sim.settle_s / self.dt)):
            sample = self.advance()
        self.t = 0.0  # the clock starts now: the state returned is stamped 0, not settle_s
        return dataclasses.replace(sample, t=0.0)

    def _box_lift(self) -> float:
        """How far the terrain's boxes raise the soles at the start (m): to the top of the highest
        box under a sole corner (the robot is placed on it; 0 on the floor itself)."""
        terrain, robot = self.config.terrain, self.config.robot
        half_length, half_width, half_gap = (
            0.5 * v for v in (robot.foot_length_m, robot.foot_width_m, robot.hip_width_m)
        )
        corners = [
            (a * half_length, b * half_gap + c * half_width)
            for a in (-1, 1)
            for b in (-1, 1)
            for c in (-1, 1)
        ]
        return max(terrain.height_at(x, y) - terrain.plane_height(x, y) for x, y in corners)

    def _end_period(
        self, raw: dict[str, FloatArray], cop_sum: FloatArray, fn_sum: float, applied: FloatArray
    ) -> SimSample:
        """An engine's ``advance`` ends here: the clock moves on one control period, and the F/T
        reactions, the contact centre of pressure and the servo torques summed over its physics
        steps become their means; then the state is read."""
        self.t += self.dt
        self._sensor_mean = {s: raw[s] / self.substeps for s in SIDES}
        self._cop = cop_sum / fn_sum if fn_sum > 1e-6 else None
        self._torque_mean = applied / self.substeps
        return self.read()

    def _reset_state(self, stand: JointCommand) -> None:
        """After an engine placed the robot: hold ``stand``, the clock and the sensor history anew."""
        self.command(stand)
        self.t = 0.0
        self._foot_vel = {s: np.zeros(3) for s in SIDES}
        self._sensor_mean = {}
        self._imu_velocity = None

    def command(self, command: JointCommand) -> None:
        """The joint-impedance command held over the next control period (rad, rad/s, N m)."""
        self.command_arrays(command.positions, command.velocities, command.efforts)

    def start(self, command: JointCommand) -> None:
        """Set the command of the next control period (the closed loop's interface; ``wait`` steps)."""
        self.command(command)

    def wait(self) -> SimSample:
        return self.advance()

    def command_arrays(self, positions: FloatArray, velocities: FloatArray, efforts: FloatArray) -> None:
        self._targets = np.asarray(positions, float).copy()
        self._target_vel = np.asarray(velocities, float).copy()
        self._effort = np.asarray(efforts, float).copy()

    def servo_torques(self, q: FloatArray, qdot: FloatArray) -> FloatArray:
        """One physics step's joint torques from the held command, clipped to the torque limits."""
        tau = self._effort + self.stiffness * (self._targets - q) + self.damping * (self._target_vel - qdot)
        # np.clip's own overhead, four times per control period, is most of this line's cost.
        self._applied = np.minimum(np.maximum(tau, -self.torque_limits), self.torque_limits)
        return self._applied

    def push(self, force_world: FloatArray, t_start: float, duration_s: float) -> None:
        """A constant force (N, world) on the pelvis's centre of mass over ``[t_start, t_start +
        duration_s)`` of sim time: the evaluation's push, not a helper (nothing else touches the body)."""
        self._push = (np.asarray(force_world, float).copy(), float(t_start), float(t_start + duration_s))

    def pushing(self, t: float) -> FloatArray | None:
        """The push's force at sim time ``t`` (N, world), or None."""
        if self._push is not None and self._push[1] - 1e-9 <= t < self._push[2] - 1e-9:
            return self._push[0]
        return None

    def foot_wrench(
        self,
        side: str,
        reaction: FloatArray,
        frame_pos: FloatArray,
        rot: FloatArray,
        foot_com: FloatArray,
        foot_vel: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The ground wrench on one foot from its F/T sensor's reaction (the wrench the ankle applies
        to the foot, world axes, about the sensor's origin ``frame_pos``), corrected for the foot's
        weight and acceleration: (world wrench about the sole centre, the same in the sole's axes,
        the sole centre)."""  # fmt: skip
        sole = frame_pos + rot @ np.array([0.0, 0.0, -self.ankle_height])
        acc = (foot_vel - self._foot_vel[side]) / self.dt
        self._foot_vel[side] = foot_vel
        wrench = ground_wrench(
            reaction[:3], reaction[3:], frame_pos, sole, self.foot_mass, foot_com, acc, self.gravity
        )
        return wrench, to_sole_frame(wrench, rot), sole

    def sample(
        self,
        com: FloatArray,
        com_vel: FloatArray,
        base_pos: FloatArray,
        rotation: FloatArray,
        omega_world: FloatArray,
        pelvis_velocity: FloatArray,
        joint_pos: FloatArray,
        joint_vel: FloatArray,
        feet: dict[str, tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
        cop_contact: FloatArray | None,
    ) -> SimSample:
        """The sample of this state: ``feet`` gives each side's (world wrench about the sole, the
        same in the sole's axes, the sole centre, the sole's rotation); the force-sensor ZMP and the
        readings are made here, the same for every engine."""
        wrench = {s: feet[s][0] for s in SIDES}
        wrench_sole = {s: feet[s][1] for s in SIDES}
        sole = {s: feet[s][2] for s in SIDES}
        return SimSample(
            t=self.t,
            com=com,
            com_vel=com_vel,
            base_pos=base_pos,
            base_yaw=float(np.arctan2(rotation[1, 0], rotation[0, 0])),
            pelvis=PelvisState(rotation, omega_world),
            joint_pos=joint_pos,
            joint_vel=joint_vel,
            joint_torque=self._torque_mean.copy(),
            wrench=wrench,
            wrench_sole=wrench_sole,
            sole=sole,
            sole_rotation={s: feet[s][3] for s in SIDES},
            zmp=zmp_from_wrenches([wrench[s] for s in SIDES], [sole[s] for s in SIDES]),
            cop_contact=cop_contact,
            sensors=self._sensors(rotation, omega_world, pelvis_velocity, joint_pos, joint_vel, wrench_sole),
        )

    def _sensors(
        self,
        rotation: FloatArray,
        omega_world: FloatArray,
        pelvis_velocity: FloatArray,
        joint_pos: FloatArray,
        joint_vel: FloatArray,
        wrench_sole: dict[str, FloatArray],
    ) -> SensorReadings:
        """The hardware's readings of this state: encoders, the pelvis IMU (at the pelvis frame's
        origin, whose world velocity is ``pelvis_velocity``), the F/T sensors, each with its noise
        (``sim.yaml``) when ``sim.sensor_noise`` is on."""
        # The change of the pelvis origin's velocity over the period is the IMU's acceleration
        # (zero on the first reading).
        previous, self._imu_velocity = self._imu_velocity, pelvis_velocity
        acceleration = (pelvis_velocity - previous) / self.dt if previous is not None else np.zeros(3)
        specific_force = rotation.T @ (acceleration - self.gravity)
        gyro = rotation.T @ omega_world
        efforts = self._torque_mean.copy()
        wrenches = {side: w.copy() for side, w in wrench_sole.items()}
        if self._noise is not None:
            noise = self._noise.standard_normal(self._noise_scale.size) * self._noise_scale
            n = len(joint_pos)
            joint_pos = joint_pos + noise[:n]
            joint_vel = joint_vel + noise[n : 2 * n]
            efforts = efforts + noise[2 * n : 3 * n]
            imu = noise[3 * n : 3 * n + 9]
            rotation = rotation @ pin.exp3(imu[:3])
            gyro = gyro + imu[3:6]
            specific_force = specific_force + imu[6:]
            for k, side in enumerate(SIDES):
                wrenches[side] = wrenches[side] + noise[3 * n + 9 + 6 * k : 3 * n + 15 + 6 * k]
        return SensorReadings(
            self.t, joint_pos, joint_vel, efforts, ImuReading(rotation, gyro, specific_force), wrenches
        )

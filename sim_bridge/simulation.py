"""The PyBullet world: the robot description on a flat floor, with joint servos and F/T sensing.

The simulator stands in for the hardware: it knows the robot description and nothing of the
controller. It is placed in the posture it is first commanded, soles on the floor, and holds that
command for ``sim.settle_s`` so the contacts come to rest (``place_and_settle``), as a robot is
lowered to the ground from its harness. No hidden helpers after that: the base is free (no
constraint holds it up), nothing is teleported, no force is applied to the body; only the joint
torques move it, within the torque limits of the description. Each 4 ms control period runs
``physics_substeps`` physics steps.

The joints track their commanded angles as a torque-controlled robot's joint servos do: at every
physics step ``tau = effort + K (q_cmd - q) + D (qdot_cmd - qdot)``, clipped to the torque limits,
with the gains of ``sim.yaml`` and the command (angle, velocity, feedforward torque) held over the
control period. PyBullet's own velocity motors are switched off.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
import pybullet_data
from numpy.typing import NDArray
from pybullet_utils.bullet_client import BulletClient

from irf_gait_ros.config import Config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.robot.description import (
    SIDES,
    actuated_joint_names,
    describe_robot,
    foot_link,
    is_leg_joint,
    sensor_joint,
    write_urdf,
)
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


class _Client(BulletClient):
    """BulletClient that binds each PyBullet function to its client once, not on every call."""

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        if name != "disconnect":
            self.__dict__[name] = attribute  # found by normal lookup from now on
        return attribute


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
        self.reset(*base_pose_on_floor(self.config, command.positions), command)
        sample = self.read()
        for _ in range(round(self.config.sim.settle_s / self.dt)):
            sample = self.advance()
        self.t = 0.0  # the clock starts now: the state returned is stamped 0, not settle_s
        return dataclasses.replace(sample, t=0.0)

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
        self._applied = np.clip(tau, -self.torque_limits, self.torque_limits)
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
        rng, sim = self._noise, self.config.sim
        if rng is not None:
            n = len(joint_pos)
            joint_pos = joint_pos + rng.normal(0.0, sim.encoder_noise_rad, n)
            joint_vel = joint_vel + rng.normal(0.0, sim.joint_velocity_noise_radps, n)
            efforts = efforts + rng.normal(0.0, sim.joint_effort_noise_nm, n)
            rotation = rotation @ pin.exp3(rng.normal(0.0, sim.imu_orientation_noise_rad, 3))
            gyro = gyro + rng.normal(0.0, sim.gyro_noise_radps, 3)
            specific_force = specific_force + rng.normal(0.0, sim.accelerometer_noise_mps2, 3)
            for side in SIDES:
                wrenches[side] = wrenches[side] + np.concatenate(
                    [rng.normal(0.0, sim.ft_force_noise_n, 3), rng.normal(0.0, sim.ft_moment_noise_nm, 3)]
                )
        return SensorReadings(
            self.t, joint_pos, joint_vel, efforts, ImuReading(rotation, gyro, specific_force), wrenches
        )


class SimulatedRobot(RobotSimulator):
    """One robot in one PyBullet client (DIRECT by default, GUI on request)."""

    def __init__(self, config: Config, gui: bool = False) -> None:
        super().__init__(config)
        sim = config.sim
        if gui and not os.environ.get("DISPLAY"):
            # PyBullet would end the whole process on a failed GUI connection.
            raise IrfGaitError("the PyBullet window (--gui) needs a display, and DISPLAY is not set")
        self.client = _Client(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        c = self.client
        c.setTimeStep(self.dt / self.substeps)
        c.setGravity(0.0, 0.0, -config.robot.gravity_mps2)
        # Sensor wrenches in world axes, moments about the joint origin (the sensor's own point);
        # PyBullet's default is the child link's axes about its centre of mass.
        c.setPhysicsEngineParameter(
            numSolverIterations=sim.solver_iterations,
            jointFeedbackMode=pybullet.JOINT_FEEDBACK_IN_WORLD_SPACE | pybullet.JOINT_FEEDBACK_IN_JOINT_FRAME,
        )
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.floor = c.loadURDF("plane.urdf")
        # PyBullet loads a URDF from a file only; it reads it whole, so the file goes right after.
        with tempfile.TemporaryDirectory(prefix="irf_gait_urdf_") as folder:
            self.robot = c.loadURDF(
                str(write_urdf(config, Path(folder))),
                [0.0, 0.0, 1.0],
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                useFixedBase=False,
            )
        index = {c.getJointInfo(self.robot, i)[1].decode(): i for i in range(c.getNumJoints(self.robot))}
        self.link_index = {
            c.getJointInfo(self.robot, i)[12].decode(): i for i in range(c.getNumJoints(self.robot))
        }
        self.joints = [index[n] for n in self.joint_names]
        self.sensor = {s: index[sensor_joint(s)] for s in SIDES}
        self.foot = {s: self.link_index[foot_link(s)] for s in SIDES}
        # Torque control: PyBullet's default velocity motors would otherwise hold every joint.
        c.setJointMotorControlArray(
            self.robot, self.joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self.joints)
        )
        for s in SIDES:
            c.enableJointForceTorqueSensor(self.robot, self.sensor[s], True)
            c.changeDynamics(
                self.robot,
                self.foot[s],
                lateralFriction=sim.friction,
                spinningFriction=sim.spinning_friction,
                contactStiffness=sim.contact_stiffness,
                contactDamping=sim.contact_damping,
            )
        c.changeDynamics(self.floor, -1, lateralFriction=sim.friction, spinningFriction=sim.spinning_friction)
        self.masses = np.array(
            [c.getDynamicsInfo(self.robot, -1)[0]]
            + [c.getDynamicsInfo(self.robot, i)[0] for i in range(c.getNumJoints(self.robot))]
        )

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def reset(self, base_position: FloatArray, base_quaternion: FloatArray, stand: JointCommand) -> None:
        """Place the robot at rest: pelvis frame pose (xyz, quaternion xyzw) and a command to hold."""
        c = self.client
        pos, quat = np.asarray(base_position, float), np.asarray(base_quaternion, float)
        rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)
        # PyBullet places the base by its centre of mass, not by its link frame.
        c.resetBasePositionAndOrientation(self.robot, pos + rot @ self._base_inertial_offset(), quat)
        c.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0])
        for j, angle in zip(self.joints, stand.positions, strict=True):
            c.resetJointState(self.robot, j, float(angle), 0.0)
        self._reset_state(stand)

    def _base_inertial_offset(self) -> FloatArray:
        return np.array(self.client.getDynamicsInfo(self.robot, -1)[3])

    def _servo(self) -> None:
        """One physics step's joint torques from the held command."""
        states = self.client.getJointStates(self.robot, self.joints)
        q = np.fromiter((st[0] for st in states), float, len(states))
        qdot = np.fromiter((st[1] for st in states), float, len(states))
        applied = self.servo_torques(q, qdot)
        self.client.setJointMotorControlArray(
            self.robot, self.joints, pybullet.TORQUE_CONTROL, forces=applied.tolist()
        )

    # ----- stepping and sensing ---------------------------------------------------------------
    def advance(self) -> SimSample:
        """Advance one control period and read the sensors.

        The force/torque sensors and the contact points are sampled after every physics step and
        averaged over the control period, as a 1 kHz sensor filtered to the 4 ms cycle would be.
        """
        raw = {s: np.zeros(6) for s in SIDES}
        cop_sum, fn_sum = np.zeros(2), 0.0
        applied = np.zeros(len(self.joints))
        h = self.dt / self.substeps
        for i in range(self.substeps):
            self._servo()
            applied += self._applied
            force = self.pushing(self.t + i * h)
            if force is not None:
                position = self.client.getBasePositionAndOrientation(self.robot)[0]
                self.client.applyExternalForce(
                    self.robot, -1, force.tolist(), list(position), pybullet.WORLD_FRAME
                )
            self.client.stepSimulation()
            for s in SIDES:
                raw[s] += np.array(self.client.getJointState(self.robot, self.sensor[s])[2])
            for point in self.client.getContactPoints(self.robot, self.floor):
                cop_sum += point[9] * np.array(point[6][:2])
                fn_sum += point[9]
        self.t += self.dt
        self._sensor_mean = {s: raw[s] / self.substeps for s in SIDES}
        self._cop = cop_sum / fn_sum if fn_sum > 1e-6 else None
        self._torque_mean = applied / self.substeps
        return self.read()

    def read(self) -> SimSample:
        c = self.client
        base_pos, base_quat = c.getBasePositionAndOrientation(self.robot)
        base_vel, base_omega = c.getBaseVelocity(self.robot)
        links = c.getLinkStates(self.robot, list(range(len(self.masses) - 1)), computeLinkVelocity=1)
        positions = np.array([base_pos] + [s[0] for s in links])
        velocities = np.array([base_vel] + [s[6] for s in links])
        com = self.masses @ positions / self.masses.sum()
        com_vel = self.masses @ velocities / self.masses.sum()
        states = c.getJointStates(self.robot, self.joints)
        wrench, wrench_sole, sole, sole_rot = {}, {}, {}, {}
        for s in SIDES:
            link = links[self.foot[s]]
            frame_pos, frame_quat = np.array(link[4]), link[5]
            rot = np.array(c.getMatrixFromQuaternion(frame_quat)).reshape(3, 3)
            sole_rot[s] = rot
            reaction = (
                self._sensor_mean[s]
                if self._sensor_mean
                else np.array(c.getJointState(self.robot, self.sensor[s])[2])
            )
            # The reaction of the fixed sensor joint is the wrench the ankle (parent) applies to the
            # foot (child), here in world axes about the joint origin (checked against the contacts).
            wrench[s], wrench_sole[s], sole[s] = self.foot_wrench(
                s, reaction, frame_pos, rot, np.array(link[0]), np.array(link[6])
            )
        zmp = zmp_from_wrenches([wrench[s] for s in SIDES], [sole[s] for s in SIDES])
        pelvis_rotation = np.array(c.getMatrixFromQuaternion(base_quat)).reshape(3, 3)
        omega = np.array(base_omega)
        # The pelvis origin's velocity from the base's centre of mass (PyBullet's base point).
        pelvis_velocity = np.array(base_vel) - pin.skew(omega) @ (
            pelvis_rotation @ self._base_inertial_offset()
        )
        joint_pos = np.array([st[0] for st in states])
        joint_vel = np.array([st[1] for st in states])
        sensors = self._sensors(pelvis_rotation, omega, pelvis_velocity, joint_pos, joint_vel, wrench_sole)
        return SimSample(
            t=self.t,
            com=com,
            com_vel=com_vel,
            base_pos=self._base_frame(base_pos, base_quat),
            base_yaw=float(c.getEulerFromQuaternion(base_quat)[2]),
            pelvis=PelvisState(pelvis_rotation, omega),
            joint_pos=joint_pos,
            joint_vel=joint_vel,
            joint_torque=self._torque_mean.copy(),
            wrench=wrench,
            wrench_sole=wrench_sole,
            sole=sole,
            sole_rotation=sole_rot,
            zmp=zmp,
            cop_contact=self._cop if self._sensor_mean else self.contact_cop(),
            sensors=sensors,
        )

    def _base_frame(self, base_pos: tuple, base_quat: tuple) -> FloatArray:
        rot = np.array(self.client.getMatrixFromQuaternion(base_quat)).reshape(3, 3)
        return np.array(base_pos) - rot @ self._base_inertial_offset()

    def contact_cop(self) -> FloatArray | None:
        """Centre of pressure of all robot-floor contact points (normal-force weighted), world xy."""
        points = self.client.getContactPoints(self.robot, self.floor)
        if not points:
            return None
        forces = np.array([p[9] for p in points])
        if forces.sum() <= 1e-6:
            return None
        positions = np.array([p[6] for p in points])  # on the floor
        return (forces @ positions[:, :2]) / forces.sum()

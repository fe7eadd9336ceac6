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

import os
import tempfile
from operator import itemgetter
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
import pybullet_data
from numpy.typing import NDArray
from pybullet_utils.bullet_client import BulletClient

from irf_gait_ros.config import Config, Terrain
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import (
    SIDES,
    foot_link,
    sensor_joint,
    write_urdf,
)
from irf_gait_ros.robot.interface import JointCommand
from sim_bridge.hardware import RobotSimulator, SimSample

FloatArray = NDArray[np.float64]


class _Client(BulletClient):
    """BulletClient that binds each PyBullet function to its client once, not on every call."""

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        if name != "disconnect":
            self.__dict__[name] = attribute  # found by normal lookup from now on
        return attribute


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
        self.floor_bodies = {self.floor, *self._build_terrain(config.terrain)}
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
        self.sensor_joints = [self.sensor[s] for s in SIDES]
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
        for body in self.floor_bodies:
            c.changeDynamics(body, -1, lateralFriction=sim.friction, spinningFriction=sim.spinning_friction)
        self.masses = np.array(
            [c.getDynamicsInfo(self.robot, -1)[0]]
            + [c.getDynamicsInfo(self.robot, i)[0] for i in range(c.getNumJoints(self.robot))]
        )

    def _build_terrain(self, terrain: Terrain) -> list[int]:
        """The floor plane tilted by the terrain's slope and its boxes, as static bodies; their ids."""
        c = self.client
        if terrain.flat:
            return []
        c.resetBasePositionAndOrientation(
            self.floor, [0.0, 0.0, 0.0], quaternion_xyzw(np.array(terrain.floor_rotation()))
        )
        bodies = []
        for box in terrain.boxes:
            centre, rotation = terrain.box_pose(box)
            shape = c.createCollisionShape(
                pybullet.GEOM_BOX, halfExtents=[0.5 * box.length, 0.5 * box.width, 0.5 * box.height]
            )
            bodies.append(
                c.createMultiBody(
                    baseMass=0.0,
                    baseCollisionShapeIndex=shape,
                    basePosition=list(centre),
                    baseOrientation=quaternion_xyzw(np.array(rotation)),
                )
            )
        return bodies

    def _floor_contacts(self) -> list[tuple]:
        """The robot's contact points with the floor and the terrain's boxes."""
        return [p for p in self.client.getContactPoints(self.robot) if p[2] in self.floor_bodies]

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
        states, n = self.client.getJointStates(self.robot, self.joints), len(self.joints)
        q = np.fromiter(map(itemgetter(0), states), float, n)  # 2.4 us for both; 7 us via an array of pairs
        qdot = np.fromiter(map(itemgetter(1), states), float, n)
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
        # Python floats and one call per sensor pair: the bridge's step is the real-time loop's
        # longest part (the sums are the same, in the same order, as with numpy per point).
        raw = {s: np.zeros(6) for s in SIDES}
        cop_x, cop_y, fn_sum = 0.0, 0.0, 0.0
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
            sensors = self.client.getJointStates(self.robot, self.sensor_joints)
            for s, state in zip(SIDES, sensors, strict=True):
                raw[s] += state[2]
            for point in self._floor_contacts():
                force, (x, y, _) = point[9], point[6]
                cop_x, cop_y, fn_sum = cop_x + force * x, cop_y + force * y, fn_sum + force
        return self._end_period(raw, np.array([cop_x, cop_y]), fn_sum, applied)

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
        feet = {}
        for s in SIDES:
            link = links[self.foot[s]]
            frame_pos, frame_quat = np.array(link[4]), link[5]
            rot = np.array(c.getMatrixFromQuaternion(frame_quat)).reshape(3, 3)
            reaction = (
                self._sensor_mean[s]
                if self._sensor_mean
                else np.array(c.getJointState(self.robot, self.sensor[s])[2])
            )
            # The reaction of the fixed sensor joint is the wrench the ankle (parent) applies to the
            # foot (child), here in world axes about the joint origin (checked against the contacts).
            feet[s] = (
                *self.foot_wrench(s, reaction, frame_pos, rot, np.array(link[0]), np.array(link[6])),
                rot,
            )
        pelvis_rotation = np.array(c.getMatrixFromQuaternion(base_quat)).reshape(3, 3)
        omega = np.array(base_omega)
        # The pelvis origin's velocity from the base's centre of mass (PyBullet's base point).
        pelvis_velocity = np.array(base_vel) - pin.skew(omega) @ (
            pelvis_rotation @ self._base_inertial_offset()
        )
        return self.sample(
            com,
            com_vel,
            self._base_frame(base_pos, base_quat),
            pelvis_rotation,
            omega,
            pelvis_velocity,
            np.array([st[0] for st in states]),
            np.array([st[1] for st in states]),
            feet,
            self._cop if self._sensor_mean else self.contact_cop(),
        )

    def _base_frame(self, base_pos: tuple, base_quat: tuple) -> FloatArray:
        rot = np.array(self.client.getMatrixFromQuaternion(base_quat)).reshape(3, 3)
        return np.array(base_pos) - rot @ self._base_inertial_offset()

    def contact_cop(self) -> FloatArray | None:
        """Centre of pressure of all robot-floor contact points (normal-force weighted), world xy."""
        points = self._floor_contacts()
        if not points:
            return None
        forces = np.array([p[9] for p in points])
        if forces.sum() <= 1e-6:
            return None
        positions = np.array([p[6] for p in points])  # on the floor
        return (forces @ positions[:, :2]) / forces.sum()

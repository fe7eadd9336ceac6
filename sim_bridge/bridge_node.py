"""The `irf_sim_bridge` node: the simulated BHR-6 as a hardware interface on ROS 2 topics.

Lock-step mode (default): the bridge owns time. It publishes ``/clock`` and the robot's state, then
waits; each ``joint_commands`` message is applied and the physics advances exactly one control
period, so no cycle is dropped whatever the machine's load. While it waits it re-sends the last state
every ``resend_period_s`` of wall time (a planner that starts later still gets the handshake going).
Real-time mode: a wall timer steps the physics every control period with the latest command.

A command is a joint-impedance command (sensor_msgs/JointState): per joint the target angle, velocity
and feedforward torque, run by the simulated joint servos at every physics step. The pelvis IMU
(orientation and body-frame rate) is published on ``imu``.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import Point, PointStamped, Quaternion, Vector3, WrenchStamped
from irf_gait_msgs.msg import ComState
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.node_main import spin_main
from irf_gait_ros.planner_node import stamp_of
from irf_gait_ros.ros_params import declare_config, describe, read_config
from sim_bridge.commander import JointCommander
from sim_bridge.robot_model import SIDES
from sim_bridge.simulation import SimSample, SimulatedRobot

RELIABLE = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
MODES = ("lockstep", "realtime")


class BridgeNode(Node):
    """Owns the PyBullet robot; joint commands in, sensors (and the clock) out."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_sim_bridge", **kwargs)
        declare_config(self, load_config())
        self.config = read_config(self)
        self.mode = self.declare_parameter(
            "mode",
            "lockstep",
            ParameterDescriptor(description="lockstep (owns /clock) or realtime", read_only=True),
        ).value
        if self.mode not in MODES:
            raise ConfigError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        self.resend_period_s = self.declare_parameter("resend_period_s", 0.2).value
        self.gui = bool(self.declare_parameter("gui", False).value)
        self.frame_id = self.declare_parameter("frame_id", "world").value
        self.robot = SimulatedRobot(self.config, gui=self.gui)
        commander = JointCommander(self.config)
        half = self.config.robot.hip_width_m / 2
        soles = {"left": (np.array([0.0, half, 0.0]), 0.0), "right": (np.array([0.0, -half, 0.0]), 0.0)}
        stand = commander.stand(np.array([0.0, 0.0, self.config.robot.com_height_m]), 0.0, soles)
        self.robot.reset(stand.ik.q[:3], stand.ik.q[3:7], stand)
        # The joint-impedance command held until the next joint_commands: angle, velocity, torque.
        self.targets = stand.positions.copy()
        self.target_velocities = np.zeros_like(self.targets)
        self.efforts = stand.efforts.copy()
        self.names = commander.joint_names
        self.index = {name: i for i, name in enumerate(self.names)}
        if self.mode == "lockstep":  # the bridge is the clock: its stamps are its sim time
            self.pub_clock = self.create_publisher(ClockMsg, "/clock", 10)
        self.pub_com = self.create_publisher(ComState, "com_state", RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "joint_states", RELIABLE)
        self.pub_zmp = self.create_publisher(PointStamped, "zmp_measured", RELIABLE)
        self.pub_imu = self.create_publisher(Imu, "imu", RELIABLE)
        self.pub_wrench = {
            s: self.create_publisher(WrenchStamped, f"foot_wrench/{s}", RELIABLE) for s in SIDES
        }
        self.create_subscription(JointState, "joint_commands", self.on_command, RELIABLE)
        self.steps = 0
        self.wall_start = time.perf_counter()
        self.sample = self._settle()
        self.last_publish_wall = time.monotonic()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.mode == "lockstep":
            self.create_timer(self.resend_period_s, self.resend, clock=steady)
        else:
            self.create_timer(self.config.mpc.control_period_s, self.step_realtime, clock=steady)
        self.publish(self.sample)
        self.get_logger().info(f"mode {self.mode}; loaded configuration:\n" + describe(self.config))

    def _settle(self) -> SimSample:
        """Stand still for settle_s (before time 0 of the walk) so the contacts are at rest."""
        sample = self.robot.read()
        for _ in range(round(self.config.sim.settle_s / self.robot.dt)):
            self._apply()
            sample = self.robot.step()
        self.robot.t = 0.0
        return sample

    def _apply(self) -> None:
        self.robot.command_arrays(self.targets, self.target_velocities, self.efforts)

    def on_command(self, msg: JointState) -> None:
        """Position (rad) and, when given, velocity (rad/s) and feedforward effort (N m) per joint.

        A joint with a non-finite value keeps its previous command; velocity and effort are optional
        (empty: zero), as in sensor_msgs/JointState.
        """
        n = len(msg.name)
        if len(msg.position) != n or len(msg.velocity) not in (0, n) or len(msg.effort) not in (0, n):
            self.get_logger().warn("joint_commands: names, positions, velocities, efforts differ in length")
            return
        velocities = msg.velocity if len(msg.velocity) else [0.0] * n
        efforts = msg.effort if len(msg.effort) else [0.0] * n
        for name, position, velocity, effort in zip(msg.name, msg.position, velocities, efforts, strict=True):
            i = self.index.get(name)
            if i is not None and all(math.isfinite(v) for v in (position, velocity, effort)):
                self.targets[i], self.target_velocities[i], self.efforts[i] = position, velocity, effort
        if self.mode == "lockstep":
            self.step_once()

    def step_once(self) -> None:
        self._apply()
        self.sample = self.robot.step()
        self.steps += 1
        self.publish(self.sample)

    def step_realtime(self) -> None:
        self.step_once()

    def resend(self) -> None:
        if time.monotonic() - self.last_publish_wall > self.resend_period_s:
            self.publish(self.sample)

    def publish(self, sample: SimSample) -> None:
        self.last_publish_wall = time.monotonic()
        stamp = stamp_of(sample.t) if self.mode == "lockstep" else self.get_clock().now().to_msg()
        if self.mode == "lockstep":
            self.pub_clock.publish(ClockMsg(clock=stamp))
        com = ComState(
            position=Point(x=float(sample.com[0]), y=float(sample.com[1]), z=float(sample.com[2])),
            velocity=Vector3(
                x=float(sample.com_vel[0]), y=float(sample.com_vel[1]), z=float(sample.com_vel[2])
            ),
        )
        com.header.stamp, com.header.frame_id = stamp, self.frame_id
        joints = JointState(
            name=self.names,
            position=sample.joint_pos.tolist(),
            velocity=sample.joint_vel.tolist(),
            effort=sample.joint_torque.tolist(),
        )
        joints.header.stamp = stamp
        for side in SIDES:
            w = sample.wrench[side]
            msg = WrenchStamped()
            msg.header.stamp, msg.header.frame_id = stamp, self.frame_id
            msg.wrench.force = Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2]))
            msg.wrench.torque = Vector3(x=float(w[3]), y=float(w[4]), z=float(w[5]))
            self.pub_wrench[side].publish(msg)
        if sample.zmp is not None:
            zmp = PointStamped(point=Point(x=float(sample.zmp[0]), y=float(sample.zmp[1]), z=0.0))
            zmp.header.stamp, zmp.header.frame_id = stamp, self.frame_id
            self.pub_zmp.publish(zmp)
        imu = Imu()
        imu.header.stamp, imu.header.frame_id = stamp, "pelvis"
        quat = pin.Quaternion(sample.pelvis.rotation)
        imu.orientation = Quaternion(x=quat.x, y=quat.y, z=quat.z, w=quat.w)
        rate = sample.pelvis.rotation.T @ sample.pelvis.angular_velocity  # body frame, as an IMU gives it
        imu.angular_velocity = Vector3(x=float(rate[0]), y=float(rate[1]), z=float(rate[2]))
        self.pub_imu.publish(imu)
        self.pub_joints.publish(joints)
        self.pub_com.publish(com)  # last: it triggers the planner's next cycle

    @property
    def realtime_factor(self) -> float:
        wall = time.perf_counter() - self.wall_start
        return self.steps * self.robot.dt / wall if wall > 0 else math.inf

    def destroy_node(self) -> None:
        self.robot.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(BridgeNode, args))


if __name__ == "__main__":
    main()

"""The `irf_state_estimator` node: thin ROS 2 wiring around the robot's state estimator.

It reads what the robot's hardware measures (``joint_states``, ``imu``, ``foot_wrench/left`` and
``foot_wrench/right``) and, once the four readings of one control cycle (one stamp) are in, runs
``estimation.KinematicInertialEstimator`` on them and publishes ``com_state`` (the estimated COM,
the sole poses and contact weights it stands on) and ``odom`` (the pelvis, nav_msgs/Odometry). A
reading sent again with the same stamp (the simulator re-sends its state while it waits in
lock-step) is answered with the same estimate, not estimated twice. Readings are gathered by stamp,
so a cycle whose readings arrive interleaved with the next one's (a loaded machine) is not lost. It
never reads the simulator's truth (evaluation only).

Every reading passes ``estimation.ReadingGuard`` first: one that is not finite, past its sensor's
range, malformed, or stamped out of order or far from the robot's time is dropped and counted, and
the estimate goes on with the good ones (a cycle missing a reading is skipped; the planner advances
by the next state's stamp). Its health goes to ``/diagnostics`` once a second: estimates made,
readings dropped by reason, the readings' period, the feet in contact.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import WrenchStamped
from irf_gait_msgs.msg import ComState
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from irf_gait_ros.config import default_config_dir
from irf_gait_ros.estimation.kinematic_inertial import Estimate, KinematicInertialEstimator
from irf_gait_ros.estimation.reading_guard import ON_TIME, REASONS, RESENT, ReadingGuard
from irf_gait_ros.robot.description import SIDES, actuated_joint_names
from irf_gait_ros.robot.interface import SensorReadings
from irf_gait_ros.ros.common import (
    NEWEST,
    RELIABLE,
    imu_reading_of,
    seconds_of,
    set_pose,
    set_quaternion,
    set_wrench,
    set_xyz,
    wrench_array,
)
from irf_gait_ros.ros.diagnostics import (
    DIAGNOSTICS_PERIOD_S,
    OK,
    WARN,
    DiagnosticsPublisher,
    TimingStats,
    status,
)
from irf_gait_ros.ros.node_main import declare_rt_priority, spin_main
from irf_gait_ros.ros.params import describe, node_config

SECTIONS = ("robot", "mpc", "sim", "estimation")
PENDING_STAMPS = 8  # incomplete cycles kept waiting for their last reading


class EstimatorNode(Node):
    """Sensor readings in; com_state and odom out, once per control cycle."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_state_estimator", **kwargs)
        self.config = node_config(self, SECTIONS)
        declare_rt_priority(self)
        self.frame_id = self.declare_parameter("frame_id", "world").value
        self.estimator = KinematicInertialEstimator(self.config)
        self.names = actuated_joint_names()
        self.pub_com = self.create_publisher(ComState, "com_state", RELIABLE)
        self.pub_odom = self.create_publisher(Odometry, "odom", RELIABLE)
        # The two messages of an estimate, kept and filled anew for each (``com_state``, ``odometry``):
        # the last is what a re-send sends again.
        self.com_msg = ComState()
        self.com_msg.header.frame_id = self.frame_id
        self.odom_msg = Odometry()
        self.odom_msg.header.frame_id, self.odom_msg.child_frame_id = self.frame_id, "pelvis"
        # Nodes in this process that take each com_state as it is made, as an rclcpp component
        # container's intra-process transport would (rclpy has none: through DDS, the one message
        # per cycle cost its serialization and a copy in both nodes).
        self.listeners: list[Callable[[ComState], None]] = []
        # Readings by stamp until the four of one stamp are in: under load the next cycle's joint
        # states may arrive before this cycle's last wrench, and neither cycle must be lost.
        self.pending: dict[float, dict[str, object]] = {}
        # The last estimate: its stamp, the estimate and its two messages (re-sent for a re-send).
        self.last: tuple[float, Estimate, tuple[ComState, Odometry | None]] | None = None
        self.estimates = 0
        self.guard = ReadingGuard(self.config, self.names)
        # Complete-or-not cycles stamped off the robot's time: a restarted robot's (ReadingGuard).
        self.off_time: dict[float, dict[str, object]] = {}
        self.periods = TimingStats()  # between the stamps of two estimates
        self.estimate_times = TimingStats()  # the last reading of a stamp to its com_state sent, wall
        self.last_estimate_wall = -float("inf")
        self.diagnostics = DiagnosticsPublisher(self)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics, clock=steady)
        # The newest reading of each (NEWEST): after a pause (the robot stack's process busy
        # planning a walk) the estimate resumes from the robot's present, not from a backlog. (A
        # queue of 8 kept bursts of bad packets from pushing a good reading out, but in real time
        # it made the commands lag 36 ms p50 instead of 4-8; a reading pushed out skips its cycle,
        # which the planner's catch-up and the lock-step bridge's re-send carry.)
        self.create_subscription(JointState, "joint_states", self.on_joints, NEWEST)
        self.create_subscription(Imu, "imu", self.on_imu, NEWEST)
        for side in SIDES:
            self.create_subscription(
                WrenchStamped, f"foot_wrench/{side}", lambda msg, s=side: self.on_wrench(s, msg), NEWEST
            )
        self.get_logger().info(
            f"loaded configuration from {default_config_dir()}:\n" + describe(self.config, SECTIONS)
        )

    # ----- inputs -----------------------------------------------------------------------------
    def on_joints(self, msg: JointState) -> None:
        joints = self.guard.joints(msg.name, msg.position, msg.velocity, msg.effort)
        if isinstance(joints, str):
            self._dropped("joint_states", joints)
            return
        self._reading(msg.header.stamp, "joints", joints)

    def on_imu(self, msg: Imu) -> None:
        reading = imu_reading_of(msg)
        q = msg.orientation
        reason = self.guard.imu((q.x, q.y, q.z, q.w), reading)
        if reason:
            self._dropped("imu", reason)
            return
        self._reading(msg.header.stamp, "imu", reading)

    def on_wrench(self, side: str, msg: WrenchStamped) -> None:
        values = wrench_array(msg.wrench)
        reason = self.guard.wrench(values)
        if reason:
            self._dropped(f"foot_wrench/{side}", reason)
            return
        self._reading(msg.header.stamp, side, values)

    def _dropped(self, topic: str, reason: str) -> None:
        self.get_logger().warn(f"{topic}: a reading dropped ({reason})", throttle_duration_sec=1.0)

    # ----- one estimate per control cycle -----------------------------------------------------
    def _reading(self, header_stamp, kind: str, value: object) -> None:
        t = seconds_of(header_stamp)
        where = self.guard.time_of(t, time.monotonic())
        if where == RESENT:  # a re-send: the same estimate again
            self.publish(*self.last[2])
            return
        if where == ON_TIME:
            self.pending.setdefault(t, {})[kind] = value
            self.try_estimate(t, header_stamp)
            return
        self._dropped(kind, f"{where}: stamp {t:.3f} s, robot time {self.guard.robot_time_s:.3f} s")
        # Kept aside: a run of whole cycles off the robot's time is a restarted robot.
        self.off_time.setdefault(t, {})[kind] = value
        if len(self.off_time[t]) == 2 + len(SIDES):
            readings = self.off_time.pop(t)
            self.off_time = {s: r for s, r in self.off_time.items() if s > t}
            if self.guard.complete_off_time(t, time.monotonic()):
                self.get_logger().info(f"a new robot time from {t:.3f} s: the estimate starts over")
                self.pending, self.off_time = {t: readings}, {}
                self.estimator.reset()
                self.last = None
                self.try_estimate(t, header_stamp)
        elif len(self.off_time) > PENDING_STAMPS:
            del self.off_time[min(self.off_time)]

    def try_estimate(self, t: float, header_stamp) -> None:
        """Estimate once all four readings of stamp ``t`` are in; older incomplete ones are dropped."""
        readings = self.pending[t]
        if len(readings) < 2 + len(SIDES):
            if len(self.pending) > PENDING_STAMPS:
                del self.pending[min(self.pending)]
            return
        for stamp in [s for s in self.pending if s <= t]:
            del self.pending[stamp]
        start = time.perf_counter()
        q, v, e = readings["joints"]
        wrenches = {s: readings[s] for s in SIDES}
        imu = readings["imu"]
        estimate = self.estimator.update(SensorReadings(t, q, v, e, imu, wrenches))
        self.guard.estimated(t, time.monotonic())
        if self.last is not None:
            self.periods.add(t - self.last[0])
        self.estimates += 1
        self.last_estimate_wall = time.monotonic()
        com = self.com_state(estimate, header_stamp, imu.angular_velocity, wrenches)
        self.publish(com, None, started=start)
        odom = self.odometry(estimate, header_stamp)
        self.last = (t, estimate, (com, odom))
        self._send_odometry(odom)

    def publish_diagnostics(self) -> None:
        age = time.monotonic() - self.last_estimate_wall
        values: dict[str, object] = {
            "estimates": self.estimates,
            "readings dropped": sum(self.guard.dropped.values()),
            **{f"readings dropped: {reason}": self.guard.dropped[reason] for reason in REASONS},
            "last estimate age [s]": age,
        }
        values |= self.periods.figures("reading period") | self.estimate_times.figures("estimate")
        if self.last is not None:
            weights = self.last[1].contact_weights
            values |= {f"{side} contact weight": float(weights[side]) for side in SIDES}
        stale = age > 0.5
        level, message = (WARN, "no complete readings for 0.5 s") if stale else (OK, "ok")
        self.diagnostics.publish([status("irf_state_estimator: estimate", level, message, values)])

    def com_state(
        self, estimate: Estimate, stamp, gyro_pelvis: np.ndarray, wrenches: dict[str, np.ndarray]
    ) -> ComState:
        """``com_state`` of one estimate: the COM state and what it stands on, with the cycle's IMU
        attitude and rate (pelvis frame) and the F/T wrenches (sole frames), so that it is the
        controller's whole measurement of the cycle."""
        com = self.com_msg  # one message, filled anew each cycle (``common.set_xyz``)
        com.header.stamp = stamp
        set_xyz(com.position, estimate.com)
        set_xyz(com.velocity, estimate.com_velocity)
        set_pose(com.left_sole, *estimate.soles["left"])
        set_pose(com.right_sole, *estimate.soles["right"])
        com.left_contact = float(estimate.contact_weights["left"])
        com.right_contact = float(estimate.contact_weights["right"])
        set_quaternion(com.pelvis_orientation, estimate.base_rotation)
        set_xyz(com.pelvis_angular_velocity, gyro_pelvis)
        set_wrench(com.left_wrench, wrenches["left"])
        set_wrench(com.right_wrench, wrenches["right"])
        return com

    def odometry(self, estimate: Estimate, stamp) -> Odometry | None:
        """``odom`` of one estimate; None while nobody reads it (building it cost 0.09 ms of each
        real-time cycle)."""
        if not self.pub_odom.get_subscription_count():
            return None
        odom = self.odom_msg
        odom.header.stamp = stamp
        set_pose(odom.pose.pose, estimate.base_position, estimate.base_rotation)
        set_xyz(odom.twist.twist.linear, estimate.base_rotation.T @ estimate.base_velocity)
        set_xyz(odom.twist.twist.angular, estimate.base_rotation.T @ estimate.base_angular_velocity)
        return odom

    def publish(self, com: ComState, odom: Odometry | None, started: float | None = None) -> None:
        """Send an estimate: ``com_state`` first, then its listeners (in ``irf_robot_stack``, the
        planner's cycle), and the odometry after them, off the path from the readings to the
        command (in lock-step, before them it held up every cycle by its making and sending).
        ``started``: when its making began (``perf_counter``), for the estimate's time in
        /diagnostics (up to ``com_state`` sent)."""
        # A topic nobody reads costs no serialization (in the robot stack, com_state often).
        if self.pub_com.get_subscription_count():
            self.pub_com.publish(com)
        if started is not None:
            self.estimate_times.add(time.perf_counter() - started)
        for listener in self.listeners:
            listener(com)
        self._send_odometry(odom)

    def _send_odometry(self, odom: Odometry | None) -> None:
        if odom is not None and self.pub_odom.get_subscription_count():
            self.pub_odom.publish(odom)


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(EstimatorNode, args))


if __name__ == "__main__":
    main()

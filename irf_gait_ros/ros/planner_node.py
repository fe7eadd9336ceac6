"""The `irf_planner` node: thin ROS 2 wiring around the robot's GaitController (plan, IK, feedback).

The robot's state comes from the estimator (``irf_state_estimator``: ``com_state``, with the sole
poses and contact weights it stands on) and the IMU; it never reads the simulator's truth. A walk
that starts from standing starts where the estimate puts the feet (re-anchoring).

Cycle trigger: on sim time (``use_sim_time``) one control cycle runs per ``com_state`` of a new sim
time, which is the lock-step handshake with the bridge (the bridge steps 4 ms per ``joint_commands``),
so no cycle is ever dropped; on wall time a 4 ms timer runs the cycle. A steady-clock watchdog reports
FAULT when ``com_state`` stops for longer than ``com_timeout_s``, whatever the sim clock does.
Until the first state arrives, the standing command is sent every ``STANDING_RESEND_S``, so that the
robot (or the simulator, which places itself in the posture it is first commanded) can start.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Twist, Vector3
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time as RosTime
from sensor_msgs.msg import Imu, JointState
from visualization_msgs.msg import Marker, MarkerArray

from irf_gait_ros.control.gait_controller import ControlCycle, GaitController, Measurement
from irf_gait_ros.errors import IrfGaitError, RequestError
from irf_gait_ros.planning.azr import box_boundary
from irf_gait_ros.planning.session import FAULT, WALKING, command_request
from irf_gait_ros.ros.common import (
    LATCHED,
    RELIABLE,
    array_of,
    pelvis_of,
    point,
    pose_arrays,
    seconds_of,
    sole_pose,
    stamp_of,
    vector,
    yaw_quaternion,
)
from irf_gait_ros.ros.node_main import spin_main
from irf_gait_ros.ros.params import describe, node_config

SECTIONS = ("robot", "gait", "mpc", "control", "sim")  # sim: the body the controller's model is built of
CMD_VEL_STEPS = 4  # steps planned ahead per cmd_vel; the walk stops with a closing step when they stop
STANDING_RESEND_S = 0.2  # until the robot answers, its standing command is sent this often (steady)


def _param(
    node: Node, name: str, value: object, description: str, lo: float | None = None, hi: float | None = None
):
    descriptor = ParameterDescriptor(description=description)
    if lo is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    return node.declare_parameter(name, value, descriptor).value


class PlannerNode(Node):
    """Turn commands and COM state in; setpoints, joint commands and status out, one cycle per 4 ms."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_planner", **kwargs)
        self.config = node_config(self, SECTIONS)
        self.com_timeout_s = _param(
            self, "com_timeout_s", 0.5, "FAULT when com_state stops this long [s]", 0.02, 10.0
        )
        self.status_period_s = _param(self, "status_period_s", 0.5, "periodic status [s]", 0.05, 60.0)
        self.cmd_vel_timeout_s = _param(
            self, "cmd_vel_timeout_s", 0.5, "cmd_vel is stale after [s]", 0.05, 10.0
        )
        self.viz_period_s = _param(self, "viz_period_s", 0.2, "Path and MarkerArray period [s]", 0.02, 10.0)
        self.frame_id = _param(self, "frame_id", "world", "frame of all world-frame outputs")
        self.use_sim = bool(self.get_parameter("use_sim_time").value)

        self.controller = GaitController(self.config)
        self.session = self.controller.session
        self.dt = self.config.mpc.control_period_s
        self.pub_setpoint = self.create_publisher(GaitSetpoint, "gait_setpoint", RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "joint_commands", RELIABLE)
        self.pub_status = self.create_publisher(PlannerStatus, "planner_status", LATCHED)
        self.pub_path = self.create_publisher(Path, "planned_com_path", RELIABLE)
        self.pub_markers = self.create_publisher(MarkerArray, "footprints", RELIABLE)
        self.create_subscription(TurnCommand, "turn_command", self.on_turn_command, RELIABLE)
        self.create_subscription(Twist, "cmd_vel", self.on_cmd_vel, RELIABLE)
        self.create_subscription(ComState, "com_state", self.on_com_state, RELIABLE)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, RELIABLE)
        self.create_subscription(PointStamped, "zmp_measured", self.on_zmp, RELIABLE)
        self.create_subscription(Imu, "imu", self.on_imu, RELIABLE)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.watchdog, clock=steady)
        self.create_timer(self.status_period_s, self.publish_status, clock=steady)
        self.create_timer(self.viz_period_s, self.publish_viz, clock=steady)
        self.create_timer(STANDING_RESEND_S, self.send_standing_until_state, clock=steady)
        if not self.use_sim:
            self.create_timer(self.dt, self.on_timer)
        self.pelvis = None  # PelvisState from the IMU; none yet: no attitude control
        self.state: Measurement | None = None  # the estimator's (com_state); none yet: no feedback
        self.zmp_measured: np.ndarray | None = None
        self.joint_positions: dict[str, float] = {}
        self.last_state_wall = time.monotonic()
        self.have_state = False
        self.last_stamp = -math.inf
        self.sim_time = 0.0
        self.cycle_times: deque[float] = deque(maxlen=2000)
        self.cycles = 0
        self.cmd_vel_last = -math.inf
        self.cmd_vel_replanned = -math.inf
        self.publish_status()
        self.get_logger().info("loaded configuration:\n" + describe(self.config, SECTIONS))

    # ----- inputs -----------------------------------------------------------------------------
    def on_turn_command(self, msg: TurnCommand) -> None:
        self._apply(msg.steps, msg.step_length, msg.step_duration, msg.radius, int(msg.direction), msg.model)

    def _apply(self, *command, quiet: bool = False) -> bool:
        """A TurnCommand's fields (SI) as a walk: accepted, or REJECTED with the reason."""
        try:
            message = self.controller.request(command_request(self.config, *command), self._measurement())
        except RequestError as exc:
            self._busy_done()
            self.get_logger().warn(f"rejected: {exc}")
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {exc}"))
            return False
        self._busy_done()
        if not quiet:
            self.get_logger().info(message)
        self.publish_status()
        return True

    def _busy_done(self) -> None:
        """Checking a plan blocks this node's executor; the COM state that waited is not missing."""
        self.last_state_wall = max(self.last_state_wall, time.monotonic())

    def on_cmd_vel(self, msg: Twist) -> None:
        """Forward speed and yaw rate: radius v / w; walking continues while commands keep coming."""
        v, w = float(msg.linear.x), float(msg.angular.z)
        now = time.monotonic()
        self.cmd_vel_last = now
        if not (math.isfinite(v) and math.isfinite(w)):
            self.publish_status(override=(PlannerStatus.REJECTED, "rejected: cmd_vel is not finite"))
            return
        if v <= 1e-3:
            return  # standing still (or backwards, which this gait does not do): let the walk end
        walking = self.session.state == WALKING
        step_time = self.config.gait.step_duration_s
        if walking and now - self.cmd_vel_replanned < step_time:
            return  # at most one change per step
        radius = math.inf if abs(w) < 1e-3 else v / abs(w)
        direction = 1 if w > 0 else -1
        if self._apply(CMD_VEL_STEPS, v * step_time, step_time, radius, direction, "", quiet=walking):
            self.cmd_vel_replanned = now

    def on_com_state(self, msg: ComState) -> None:
        self.last_state_wall = time.monotonic()
        if not self.have_state:
            self.have_state = True
            if self.session.state == FAULT:
                self.session.recover()
                self.publish_status()
        stamp = seconds_of(msg.header.stamp)
        state = self._state_of(msg)
        if state is not None:
            self.state = state
        if not self.use_sim:
            return
        if stamp < self.last_stamp - 1e-9:
            self.get_logger().warn(
                f"sim time went back ({self.last_stamp:.3f} -> {stamp:.3f} s): a restarted simulator"
            )
        elif stamp <= self.last_stamp + 1e-9:
            return  # the same state again (the bridge re-sends it while it waits)
        self.last_stamp = stamp
        self.sim_time = stamp
        self.control_cycle(stamp + self.dt)

    @staticmethod
    def _state_of(msg: ComState) -> Measurement | None:
        """The estimator's COM state and what it stands on (None when not finite)."""
        com, vel = array_of(msg.position), array_of(msg.velocity)
        weights = {"left": float(msg.left_contact), "right": float(msg.right_contact)}
        soles = {"left": pose_arrays(msg.left_sole), "right": pose_arrays(msg.right_sole)}
        values = [*com, *vel, *weights.values(), *(x for p, r in soles.values() for x in (*p, *r.ravel()))]
        if not all(math.isfinite(v) for v in values):
            return None
        if not any(weights.values()):  # nothing stands on the ground (or an older estimator)
            return Measurement(com=com, com_velocity=vel)
        return Measurement(com=com, com_velocity=vel, soles=soles, sole_forces=weights)

    def _measurement(self) -> Measurement:
        """This cycle's measurement: the estimator's state with the newest IMU reading."""
        state = self.state if self.state is not None else Measurement()
        return Measurement(self.pelvis, state.com, state.com_velocity, state.soles, state.sole_forces)

    def on_joint_states(self, msg: JointState) -> None:
        self.joint_positions = dict(zip(msg.name, msg.position, strict=False))

    def on_imu(self, msg: Imu) -> None:
        pelvis = pelvis_of(msg)
        if pelvis is not None:
            self.pelvis = pelvis

    def on_zmp(self, msg) -> None:
        self.zmp_measured = np.array([msg.point.x, msg.point.y])

    def on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        self.control_cycle(now)

    # ----- the control cycle ------------------------------------------------------------------
    def control_cycle(self, t_command: float) -> None:
        start = time.perf_counter()
        before = self.session.state
        try:
            cycle = self.controller.cycle(self._measurement())
        except IrfGaitError as exc:  # nothing returns garbage: stop walking, keep standing
            self.session.fault(f"planner failed mid-walk: {exc}")
            self.get_logger().error(self.session.message)
            self.publish_status()
            return
        stamp = stamp_of(t_command)
        self._publish_joints(cycle, stamp)
        planned = cycle.planned
        if planned.walking and planned.output is not None:
            self.pub_setpoint.publish(self._setpoint(planned, stamp))
        if planned.message:
            self.get_logger().warn(planned.message)
            self.session.message = planned.message
        self.cycles += 1
        self.cycle_times.append(time.perf_counter() - start)
        if self.session.state != before:
            self.publish_status()

    def _publish_joints(self, cycle: ControlCycle, stamp: Time) -> None:
        joints = cycle.command.joints
        msg = JointState(
            name=self.controller.joint_names,
            position=joints.positions.tolist(),
            velocity=joints.velocities.tolist(),
            effort=joints.efforts.tolist(),  # feedforward torque of the joint impedance servo
        )
        msg.header.stamp = stamp
        self.pub_joints.publish(msg)

    def send_standing_until_state(self) -> None:
        """While the robot does not answer (before it starts, or after it was lost), offer it the
        standing command: a (simulated) robot starts from the posture it is first commanded."""
        if not self.have_state:
            planned = self.session.standing()
            cycle = ControlCycle(self.controller.standing_command(), planned)
            self._publish_joints(cycle, self.get_clock().now().to_msg())

    def _setpoint(self, planned, stamp: Time) -> GaitSetpoint:
        out = planned.output
        msg = GaitSetpoint()
        msg.header.stamp, msg.header.frame_id = stamp, self.frame_id
        msg.com = point([*out.com, planned.com[2]])
        msg.com_velocity = vector(out.com_vel)
        msg.zmp = point(out.zmp)
        msg.zmp_irf = point(out.zmp_irf)
        msg.left_foot = sole_pose(*planned.soles["left"])
        msg.right_foot = sole_pose(*planned.soles["right"])
        msg.support = int(out.support)
        msg.alpha = float(out.alpha)
        msg.dzmp = float(out.dzmp)
        return msg

    # ----- status, faults, visualisation -------------------------------------------------------
    def watchdog(self) -> None:
        silent = time.monotonic() - self.last_state_wall
        if self.have_state and silent > self.com_timeout_s:
            self.have_state = False
            if self.session.state != FAULT:
                self.session.fault(f"com_state silent for {silent:.2f} s (timeout {self.com_timeout_s} s)")
                self.get_logger().error(self.session.message)
                self.publish_status()

    def publish_status(self, override: tuple[int, str] | None = None) -> None:
        msg = PlannerStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        state, message = override or (self.session.state, self.session.message)
        if self.cycle_times and override is None:
            ms = np.array(self.cycle_times) * 1e3
            message += f" | cycle p50 {np.percentile(ms, 50):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms"
        msg.state, msg.message, msg.steps_done = int(state), message[:1000], int(self.session.steps_done)
        self.pub_status.publish(msg)

    def publish_viz(self) -> None:
        planner = self.session.planner
        if planner is None or self.session.state != WALKING:
            return
        fs = planner.footsteps
        now = RosTime(seconds=self.sim_time).to_msg() if self.use_sim else self.get_clock().now().to_msg()
        path = Path()
        path.header.stamp, path.header.frame_id = now, self.frame_id
        for p in planner.predicted_com_world():
            pose = PoseStamped()
            pose.header = path.header
            pose.pose.position = point([*p, self.config.robot.com_height_m])
            path.poses.append(pose)
        self.pub_path.publish(path)
        markers = MarkerArray()
        robot = self.config.robot
        for i, f in enumerate(fs.footholds):
            m = Marker(ns="footprints", id=i, type=Marker.CUBE, action=Marker.ADD)
            m.header = path.header
            m.pose.position = Point(x=f.x, y=f.y, z=0.005)
            m.pose.orientation = yaw_quaternion(f.yaw)
            m.scale = Vector3(x=robot.foot_length_m, y=robot.foot_width_m, z=0.01)
            m.color.r, m.color.g, m.color.b, m.color.a = (
                (0.2, 0.4, 1.0, 0.6) if f.side == "left" else (1.0, 0.3, 0.2, 0.6)
            )
            markers.markers.append(m)
        k = min(planner.k, fs.support.size - 1)
        box = fs.path.to_world(*box_boundary(fs.zmp_lo[k], fs.zmp_hi[k]).T)
        azr = Marker(ns="azr", id=0, type=Marker.POINTS, action=Marker.ADD)
        azr.header = path.header
        azr.scale = Vector3(x=0.005, y=0.005, z=0.0)
        azr.color.g, azr.color.a = 1.0, 1.0
        azr.points = [Point(x=float(p[0]), y=float(p[1]), z=0.01) for p in box]
        markers.markers.append(azr)
        self.pub_markers.publish(markers)


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(PlannerNode, args))


if __name__ == "__main__":
    main()

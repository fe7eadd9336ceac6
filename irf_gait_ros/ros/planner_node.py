"""The `irf_planner` node: thin ROS 2 wiring around the robot's GaitController (plan, IK, feedback).

The robot's state comes from the estimator (``irf_state_estimator``): each ``com_state`` is one
cycle's whole measurement (the COM, the sole poses and contact weights it stands on, the IMU's
attitude and rate and the F/T wrenches of the same readings), so a planner that fell behind and
takes the newest state never pairs it with an IMU reading of another cycle (taking the IMU from its
own queue, it did in real time: the attitude torques came from older readings, the stance foot
slipped and the robot fell). It never reads the simulator's truth. A walk that starts from
standing starts where the estimate puts the feet (re-anchoring).

Cycle trigger: one control cycle runs per ``com_state`` of a new stamp, so the robot (the bridge,
simulator or hardware) sets the rhythm: in lock-step that is the handshake (the bridge steps 4 ms per
``joint_commands``), so no cycle is ever dropped; in real time it is the hardware's 4 ms sensor cycle.
The commands are stamped with the state's stamp plus one control period, with or without
``use_sim_time``, so nodes started with no arguments agree. In lock-step each cycle is planned (MPC,
IK, feedforward) right after the command before it is sent, while the robot carries that command
out, and finished with the next state by the feedback alone (``_prepare_next``), as the in-process
loop does (``tools/sim_run.py``); in real time, when its state comes.
A steady-clock watchdog reports FAULT when ``com_state`` stops for longer than ``com_timeout_s``,
whatever the sim clock does. A pelvis tilted past ``control.fall_tilt_rad`` (the IMU in
``com_state``) is a fallen robot: FAULT, the walk (and its goal) ends, the standing command is held,
and commands are taken again once the pelvis has stayed level (below half that tilt) for 1 s.

A walk comes as a ``turn_command`` (fire and forget), a ``follow_path`` (nav_msgs/Path, world: walked
along, from a standstill), a ``walk`` action goal (accepted or rejected
with the reason on ``planner_status``; feedback at every landing; the result at the end; a cancel
ends the walk at the first double support the robot can stop in, CANCELED), or a ``cmd_vel``.
A newer command supersedes the goal in progress (aborted, with that reason). On a robot that does
not wait for its commands (no ``/clock``: real time), a change of the walk in progress is planned
in a worker process at the lowest CPU priority from a snapshot of the walk and taken over at a cycle
(``planning/change_beside.py``): planned in the cycle, it held the robot's last command
for 0.1-0.3 s, and the robot fell; planned in a thread, it slowed the cycle down. A change taken
over too near its first new step to be carried from where the walk is (its MPC has no solution:
on a loaded machine the planning took 0.65 s) is given up at its first cycle, the walk going on as
it was (``WalkSession.cycle``), and planned again from then, twice at most, before it is rejected:
it faulted the walk mid-step before. ``gait_setpoint`` goes to its listeners (monitors, a bag):
with none, it is not made. The ``stop`` service
(std_srvs/Trigger) ends the walk as a cancel does. ``/diagnostics`` carries, once a second, the
cycle's compute time (all of its work), the time from a state to its command and the state's period
(p50/p99/max), missed deadlines, QP fallbacks, input
timeouts and the estimator's health as the planner sees it.
Until the first state arrives, the standing command is sent every ``STANDING_RESEND_S``, so that the
robot (or the simulator, which places itself in the posture it is first commanded) can start.
"""

from __future__ import annotations

import math
import sys
import time
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, Twist
from irf_gait_msgs.action import Walk
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from irf_gait_ros.config import default_config_dir
from irf_gait_ros.control.gait_controller import ControlCycle, GaitController, Measurement, PreparedCycle
from irf_gait_ros.errors import IrfGaitError, RequestError
from irf_gait_ros.planning.change_beside import ChangeBeside
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import FAULT, STATE_NAMES, WALKING, CloseFeet, Halt, command_request
from irf_gait_ros.planning.twist import CLOSE_THEN_WALK, command_action, saturate, twist_request
from irf_gait_ros.planning.twist import Twist as Twist_
from irf_gait_ros.ros.common import (
    LATCHED,
    NEWEST,
    RELIABLE,
    array_of,
    destroy_action_endpoints,
    pelvis_of,
    pose_arrays,
    seconds_of,
    set_sole_pose,
    set_xyz,
    stamp_of,
    trajectory_msg,
    wrench_array,
)
from irf_gait_ros.ros.diagnostics import (
    DIAGNOSTICS_PERIOD_S,
    ERROR,
    OK,
    WARN,
    DiagnosticsPublisher,
    TimingStats,
    status,
)
from irf_gait_ros.ros.node_main import declare_rt_priority, spin_main
from irf_gait_ros.ros.params import describe, node_config
from irf_gait_ros.ros.planner_viz import PlannerViz
from irf_gait_ros.ros.walk_action import WalkGoals

SECTIONS = ("robot", "gait", "mpc", "control", "sim")  # sim: the body the controller's model is built of
PATH_MAX_STEPS = 10000  # a follow_path walk: as many steps as the path is long
CMD_VEL_STEPS = 4  # steps planned ahead per cmd_vel; the walk stops with a closing step when they stop
CMD_VEL_RETRIES = 3  # steps a cmd_vel change may be refused in a row before it is REJECTED
# A walk asked for while the robot stands by (``robot_standby``) waits for it this long (steady) at
# most: its joint_commands are not getting through.
HOLD_S = 5.0
# A hardware that reports no standby (no ``robot_standby`` publisher seen) is taken as commanded
# this long after the robot's first state: its report, latched, may take as long to be discovered.
UNREPORTED_S = 2.0
STANDING_RESEND_S = 0.2  # until the robot answers, its standing command is sent this often (steady)
LATE_PERIOD_S = 0.0005  # a state period this far off the control period is late (diagnostics)
LEVEL_AGAIN_S = 1.0  # a fallen robot's pelvis level this long (robot time): set back up
# Control periods the plan advances over at most on one state: the planner's default com_timeout_s
# (0.5 s), past which it faults anyway. A robot that played its preview through a frozen planner
# (tested to 0.3-0.5 s, README) is that much further on; the plan must follow it, not stay behind.
MAX_CATCH_UP = 125
# States (the first second at 4 ms) on each of which the planner looks for a robot that waits for
# its commands, until it finds one; then once a second (``publish_diagnostics``).
EARLY_LOOKS = 250
# A change planned beside the cycle (real time) starts at the first lift-off at least this long
# after it was asked for: planning it takes 0.08 s on a quiet machine and 0.3-0.65 s beside a
# loaded one; from the very next lift-off, it was often ready too late (planned again, twice) or
# taken over a few cycles before the step, where its MPC had no solution. Half a 0.6 s step.
CHANGE_LEAD_S = 0.3


def _param(
    node: Node, name: str, value: object, description: str, lo: float | None = None, hi: float | None = None
):
    descriptor = ParameterDescriptor(description=description)
    if lo is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    return node.declare_parameter(name, value, descriptor).value


class HeldWalk(NamedTuple):
    """A walk asked for while the robot could not be walked yet (``PlannerNode._standing_by``)."""

    command: tuple  # the TurnCommand's fields (``PlannerNode._apply``)
    path: list | None  # a follow_path's world waypoints
    since_s: float  # asked for at (steady)
    goal: bool = False  # a walk goal's: accepted, its walk not started yet


class PlannerNode(Node):
    """Turn commands and COM state in; setpoints, joint commands and status out, one cycle per 4 ms."""

    def __init__(self, subscribe_com_state: bool = True, **kwargs) -> None:
        """``subscribe_com_state`` False: an estimator in this process hands each com_state to
        ``on_com_state`` itself (``irf_robot_stack``)."""
        super().__init__("irf_planner", **kwargs)
        self.config = node_config(self, SECTIONS)
        declare_rt_priority(self)
        self.com_timeout_s = _param(
            self, "com_timeout_s", 0.5, "FAULT when com_state stops this long [s]", 0.02, 10.0
        )
        self.status_period_s = _param(self, "status_period_s", 0.5, "periodic status [s]", 0.05, 60.0)
        self.cmd_vel_timeout_s = _param(
            self,
            "cmd_vel_timeout_s",
            self.config.gait.cmd_vel_timeout_s,
            "no cmd_vel this long closes the feet and ends the walk [s]",
            0.05,
            10.0,
        )
        self.change_lead_s = _param(
            self,
            "change_lead_s",
            CHANGE_LEAD_S,
            "a change of the walk planned beside the cycle (real time) starts at the first lift-off "
            "at least this long after it was asked for [s]",
            0.0,
            2.0,
        )
        self.viz_period_s = _param(self, "viz_period_s", 0.2, "Path and MarkerArray period [s]", 0.02, 10.0)
        self.frame_id = _param(self, "frame_id", "world", "frame of all world-frame outputs")

        self.controller = GaitController(self.config)
        self.session = self.controller.session
        self.dt = self.config.mpc.control_period_s
        self.pub_setpoint = self.create_publisher(GaitSetpoint, "gait_setpoint", RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "joint_commands", RELIABLE)
        # The two messages of every cycle, kept and filled anew for each (``common.set_xyz``).
        self.command_msg = JointState(name=list(self.controller.joint_names))
        self.setpoint_msg = GaitSetpoint()
        self.setpoint_msg.header.frame_id = self.frame_id
        # Each command's preview (control/preview.py), for the hardware to play while no newer
        # command comes: stamped as the command, which it begins with.
        self.pub_trajectory = self.create_publisher(JointTrajectory, "joint_trajectory", RELIABLE)
        self.preview_on = self.config.control.preview_horizon_s > 0.0
        self.preview_every = max(1, round(self.config.control.preview_period_s / self.dt))
        self.cycles_to_preview = 0  # control cycles until the next preview is made
        self.pub_status = self.create_publisher(PlannerStatus, "planner_status", LATCHED)
        self.pub_path = self.create_publisher(Path, "planned_com_path", RELIABLE)
        self.pub_markers = self.create_publisher(MarkerArray, "footprints", RELIABLE)
        self.viz = PlannerViz(self.config.robot, self.frame_id)
        self.create_subscription(TurnCommand, "turn_command", self.on_turn_command, RELIABLE)
        self.create_subscription(Twist, "cmd_vel", self.on_cmd_vel, RELIABLE)
        self.create_subscription(Path, "follow_path", self.on_follow_path, RELIABLE)
        if subscribe_com_state:
            self.create_subscription(ComState, "com_state", self.on_com_state, NEWEST)
        self.create_subscription(PointStamped, "zmp_measured", self.on_zmp, NEWEST)
        # The robot's mode, from a hardware that reports it (``robot_standby``, latched): a walk
        # planned on the states of a robot standing by is walked by nobody (``on_robot_standby``).
        self.robot_standby: bool | None = None
        self.held: HeldWalk | None = None  # a walk waiting for the robot to take commands
        self.held_goal_canceled = False  # a held goal's cancel was accepted (the watchdog ends it)
        self.first_state_wall = math.inf
        self.create_subscription(Bool, "robot_standby", self.on_robot_standby, LATCHED)
        self.walk_server = ActionServer(
            self,
            Walk,
            "walk",
            execute_callback=self.execute_walk,
            goal_callback=self.on_walk_goal,
            handle_accepted_callback=self.on_walk_accepted,
            cancel_callback=self.on_walk_cancel,
        )
        self.create_service(Trigger, "stop", self.on_stop)
        self.diagnostics = DiagnosticsPublisher(self)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.watchdog, clock=steady)
        self.create_timer(self.status_period_s, self.publish_status, clock=steady)
        self.create_timer(self.viz_period_s, self.publish_viz, clock=steady)
        self.create_timer(STANDING_RESEND_S, self.send_standing_until_state, clock=steady)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics, clock=steady)
        self.state: Measurement | None = None  # the estimator's (com_state); none yet: no feedback
        self.zmp_measured: np.ndarray | None = None
        self.last_state_wall = time.monotonic()
        self.last_watchdog_wall = self.last_state_wall
        self.have_state = False
        self.last_stamp = -math.inf
        self.sim_time = 0.0
        # Compute time per cycle (status, diagnostics, the demo's summary: the last 2000 cycles),
        # the state's period (stamps; off the control period by more than LATE_PERIOD_S: late).
        self.compute = TimingStats(window=2000)
        # From a state to its command: the feedback of the cycle planned after the last command.
        self.latency = TimingStats(window=2000)
        self.prepared: PreparedCycle | None = None  # the next cycle, planned after the last command
        self.plan_ahead = False  # a robot that waits for its commands (``_prepare_next``)
        # Looked at on the first states too: with the once-a-second look alone, how many cycles
        # of a walk were planned ahead depended on when it started (a race seen in CI).
        self.states_to_look_at = EARLY_LOOKS
        self.planned_ahead_cycles = 0  # cycles whose command came from a cycle planned ahead
        self.reported_state = self.session.state  # the session's state as last reported by a cycle
        self.state_periods = TimingStats(target_s=self.dt, tolerance_s=LATE_PERIOD_S)
        self.missed_deadlines = 0  # cycles whose compute took longer than the control period
        self.fallbacks = 0  # cycles the MPC fell back on its previous solution
        self.walked_last_cycle = False
        self.timeouts = 0  # com_state silences past com_timeout_s
        self.invalid_states = 0  # com_state messages that were not finite
        self.fallen = False  # the pelvis tilted past control.fall_tilt_rad, not level since
        self.level_since_s = math.inf  # robot time since which a fallen robot's pelvis is level
        self.falls = 0
        self.last_imu_wall = -math.inf
        self.walk_goals = WalkGoals(self.session)  # the walk action's goal in progress
        self.cmd_vel_last = -math.inf
        self.cmd_vel_replanned = -math.inf
        self.cmd_vel_walking = False  # the walk in progress is cmd_vel's (it ends when they stop)
        self.cmd_vel_refusals = 0  # changes refused in a row (retried each step)
        self.cmd_vel_command = Twist_(0.0, 0.0, 0.0)  # the last one taken (saturated)
        self.cmd_vel_turn_since = 0.0  # the robot's time the turn in place under way was asked for
        # A change of the walk planned beside the control cycle (a robot that does not wait).
        self.change = ChangeBeside(self.session, self.change_lead_s)
        self.start_note = ""  # a walk from standing planned beside the cycle: its re-anchoring, in words
        self.publish_status()
        self.get_logger().info(
            f"loaded configuration from {default_config_dir()}:\n" + describe(self.config, SECTIONS)
        )

    # ----- inputs -----------------------------------------------------------------------------
    def on_turn_command(self, msg: TurnCommand) -> None:
        command = (msg.steps, msg.step_length, msg.step_duration, msg.radius, int(msg.direction), msg.model)
        if self._apply(*command):
            self.walk_goals.end("aborted", "superseded by a turn_command")

    # ----- the walk action and the stop service -----------------------------------------------------
    def on_walk_goal(self, goal: Walk.Goal) -> GoalResponse:
        """Start the walk now, or reject the goal (the reason goes to planner_status and the log)."""
        command = (
            goal.steps,
            goal.step_length,
            goal.step_duration,
            goal.radius,
            int(goal.direction),
            goal.model,
        )
        previous = self.walk_goals.goal
        if not self._apply(*command):
            return GoalResponse.REJECT
        if previous is not None:
            self.walk_goals.end("aborted", "superseded by a newer walk goal")
        if self.held is not None:  # accepted, its walk starts when the robot can walk
            self.held = self.held._replace(goal=True)
        self.walk_goals.started()
        return GoalResponse.ACCEPT

    def on_walk_accepted(self, goal_handle: ServerGoalHandle) -> None:
        """The walk started when its goal was accepted (or is being planned beside the cycle, or
        held for the robot); the goal is executed when the walk ends (``walk_action.WalkGoals``)."""
        held = self.held is not None and self.held.goal
        self.walk_goals.accepted(goal_handle, waiting=held or self.starting_beside)

    @property
    def starting_beside(self) -> bool:
        """A walk from the standstill is being planned beside the cycle, or waits to be taken."""
        return self.change.starting and (self.change.pending or self.change.ready)

    def execute_walk(self, goal_handle: ServerGoalHandle) -> Walk.Result:
        return self.walk_goals.execute(goal_handle)

    def on_walk_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        if goal_handle is self.walk_goals.goal and self.held is not None and self.held.goal:
            self.held, self.held_goal_canceled = None, True  # its walk never started
            return CancelResponse.ACCEPT
        if goal_handle is self.walk_goals.goal and self.starting_beside:
            self.change.drop()
            self.held_goal_canceled = True  # its walk never started
            return CancelResponse.ACCEPT
        halted = goal_handle is self.walk_goals.goal and self._halt("walk goal canceled")
        self._busy_done()  # planning the stop blocked this node's executor
        if not halted:
            return CancelResponse.REJECT
        self.get_logger().info(self.session.message)
        self.publish_status()
        return CancelResponse.ACCEPT

    def on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """End the walk at the first double support the robot can stop in."""
        response.success = self._halt("stop service")
        self._busy_done()  # planning the stop blocked this node's executor
        response.message = self.session.message if response.success else "not walking"
        if response.success:
            self.get_logger().info(self.session.message)
            self.publish_status()
        return response

    def _halt(self, reason: str) -> bool:
        """End the walk at the first double support the robot can stop in (``WalkSession.halt``);
        False when there is no walk. A robot that does not wait: the halted walk is planned beside
        the cycle (``Halt``; in the cycle it held the last command 52-186 ms, measured), superseding
        a change still being planned; given up, the walk halts in the cycle."""
        if self.starting_beside:  # a walk still being planned from the standstill: it never starts
            self.change.drop()
            self.session.message = f"stopped ({reason}) before the walk started"
            return True
        if not self.session.walking or self.session.planner.done:
            return False
        if not self._robot_waits() and self.session.plan_halt_needed():
            self.change.drop()
            self.change.ask(Halt(reason), quiet=False, now_s=time.monotonic())
            self.session.message = f"stopping ({reason}): planned beside the cycle"
            return True
        return self.session.halt(reason)

    def on_follow_path(self, msg: Path) -> None:
        """Walk along the path (world; its frame must be ``frame_id``), at the gait's default step
        length and time, as many steps as it is long; REJECTED with the reason otherwise."""
        if msg.header.frame_id not in ("", self.frame_id):
            reason = (
                f"follow_path is in frame {msg.header.frame_id!r}; this planner plans in {self.frame_id!r}"
            )
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {reason}"))
            return
        waypoints = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
        gait = self.config.gait
        command = (PATH_MAX_STEPS, gait.step_length_m, gait.step_duration_s, 0.0, 1, "")
        if self._apply(*command, path=waypoints):
            self.walk_goals.end("aborted", "superseded by a follow_path")

    def _apply(self, *command, quiet: bool = False, path: list | None = None) -> bool:
        """A TurnCommand's fields (SI) as a walk (along ``path``, world waypoints, when given):
        accepted, or REJECTED with the reason (``_walk``). Asked for while the robot cannot be
        walked yet (``_standing_by``), it is held until it can (``held``), up to ``HOLD_S``."""
        try:
            request = command_request(self.config, *command)
            if path is not None:
                request = request.along(path)
        except RequestError as exc:
            self.get_logger().warn(f"rejected: {exc}")
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {exc}"))
            return False
        self.cmd_vel_walking = False
        if not self.session.walking and self.session.state != FAULT and self._standing_by():
            self.held = HeldWalk(command, path, time.monotonic())
            message = "held until the robot takes commands (it stands by in its default posture)"
            self.get_logger().info(f"a walk {message}")
            self.publish_status(override=(self.session.state, message))
            return True
        self.held = None  # a walk held before is superseded by this one
        return self._walk(request, quiet)

    def _standing_by(self) -> bool:
        """The robot cannot be walked yet: no state of it has come, or it has taken none of this
        planner's commands (its ``robot_standby`` says so or, before that came, a hardware that
        reports it is there: a publisher of it or the lock-step bridge's ``/clock``; or neither is
        seen yet, within ``UNREPORTED_S`` of the first state: DDS discovery took 1.8 s once)."""
        if not self.have_state:
            return True
        if self.robot_standby is not None:
            return self.robot_standby
        if self.count_publishers("robot_standby") > 0 or self._robot_waits():
            return True
        return time.monotonic() - self.first_state_wall < UNREPORTED_S

    def on_robot_standby(self, msg: Bool) -> None:
        """The robot's mode. A walk asked for while it stood by starts once it takes commands: on
        a lock-step robot the standby's states come by the wall clock whether or not the commands
        get through, and a walk started on them ran a step of its plan alone (the commands not yet
        matched by DDS discovery, once for 1.8 s), the robot joining it mid-step."""
        self.robot_standby = bool(msg.data)
        self._start_held()

    def _start_held(self) -> None:
        """The walk held while the robot could not be walked, once it can."""
        if self.held is None or self._standing_by():
            return
        held, self.held = self.held, None
        self.get_logger().info("the robot takes commands: the walk held for it starts")
        if self._apply(*held.command, path=held.path):
            if held.goal:
                self.walk_goals.started()
        elif held.goal:
            self.walk_goals.end("aborted", "rejected when the robot took commands (see planner_status)")

    def _walk(self, request: WalkRequest, quiet: bool = False, report: bool = True) -> bool:
        """Start or change the walk ``request`` asks for: accepted, or REJECTED with the reason
        (``report`` False: a refusal is only logged, as a stream of commands retries it). On a robot
        that does not wait for its commands, the walk, or the change of the walk in progress, is
        planned beside the control cycle (``_plan_beside``), and accepted when it is taken over."""
        try:
            if not self._robot_waits():
                # The standstill moves to the measured pose first, as in the cycle (cheap).
                walking = self.session.walking
                self.start_note = "" if walking else self.controller.reanchor(self._measurement())
                return self._plan_beside(request, quiet)
            message = self.controller.request(request, self._measurement())
        except RequestError as exc:
            self._busy_done()
            if not report:
                self.get_logger().info(f"not taken at this step, retried at the next: {exc}")
                return False
            self.get_logger().warn(f"rejected: {exc}")
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {exc}"))
            return False
        self._busy_done()
        if not quiet:
            self.get_logger().info(message)
        self.publish_status()
        return True

    def _robot_waits(self) -> bool:
        """True when the robot's time is simulated (a ``/clock`` publisher: the lock-step bridge),
        so it waits for each command and a change may be planned in the control cycle's thread."""
        return self.count_publishers("/clock") > 0

    def _plan_beside(self, request: WalkRequest, quiet: bool) -> bool:
        """Plan a walk, or a change of the walk in progress, beside the control cycle (``ChangeBeside``);
        ``_take_change`` hands it over at a cycle. One change at a time: REJECTED meanwhile; but a
        walk from the standstill not yet started is superseded by a newer one, as it would be once
        started."""
        if self.starting_beside:
            self.change.drop()
        if self.change.ask(request, quiet, time.monotonic()):
            return True
        reason = "a change of the walk is being planned; send it again in a moment"
        self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {reason}"))
        return False

    def _take_change(self) -> None:
        """At a cycle: adopt the change planned beside it, once it is ready (or report why not)."""
        taken = self.change.take()
        if taken is None:
            return
        if taken.refusal:
            self._retry_or_reject(taken.refusal, taken.retriable)
            return
        if self.change.starting and self.start_note:
            self.session.message = f"{taken.message} ({self.start_note})"
        if not self.change.quiet:
            planned_in = time.monotonic() - self.change.asked_s
            self.get_logger().info(f"{self.session.message} [planned beside the cycle in {planned_in:.2f} s]")
        self.publish_status()

    def _retry_or_reject(self, reason: str, retriable: bool) -> None:
        """A change planned beside the cycle that did not take: too late for its step, or given up
        at its first cycle (``WalkSession.cycle``; the walk went on as it was). When ``retriable``,
        it is planned again from now, twice at most (``ChangeBeside.retry``); otherwise, or then,
        it is rejected with the reason."""
        if retriable and self.change.retry(time.monotonic()):
            return
        if isinstance(self.change.request, CloseFeet | Halt):  # the walk must end all the same
            self.get_logger().warn(f"the stop could not be planned beside the cycle ({reason}): stopping")
            self.session.halt(self.change.request.reason)
            self.publish_status()
            return
        self.get_logger().warn(f"rejected: {reason}")
        self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {reason}"))
        self.walk_goals.end("aborted", f"rejected: {reason}")

    def _busy_done(self) -> None:
        """Checking a plan blocks this node's executor; the COM state that waited is not missing."""
        self.last_state_wall = max(self.last_state_wall, time.monotonic())

    def on_cmd_vel(self, msg: Twist) -> None:
        """A body-frame velocity, as nav2 and teleop send it (``planning/twist.py``): forward or
        backward, sideways, turning, in place, any mix. Saturated to ``gait.yaml``'s limits (the
        status says so); not finite: REJECTED. A change is taken from the next step, at most once
        per step (a walk of another kind closes the feet and goes on from them without a stop);
        zero, or no command for ``cmd_vel_timeout_s``, closes the feet and ends the walk."""
        now = time.monotonic()
        try:
            velocity = Twist_(float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))
            command, note = saturate(velocity, self.config)
        except RequestError as exc:
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {exc}"))
            return
        self.cmd_vel_last = now
        walking = self.session.state == WALKING
        if not walking and not command.still and self._standing_by():  # the next message brings it again
            self.get_logger().info("cmd_vel waits: the robot stands by", throttle_duration_sec=1.0)
            return
        if command.still:
            if walking and self.cmd_vel_walking:
                self._close_cmd_vel_walk("cmd_vel is zero")
            self.cmd_vel_command = command
            return
        step_time = self.config.gait.step_duration_s
        same = command == self.cmd_vel_command
        if walking and self.cmd_vel_walking and now - self.cmd_vel_replanned < step_time:
            return  # at most one change per step: the messages after it bring the command again
        model = self.session.planner.footsteps.request.model if walking else self.config.gait.model
        request = twist_request(command, self.config, CMD_VEL_STEPS, model)
        if walking and self.session.queued is not None:
            self.session.queued = request  # the walk of another kind waits for the feet to close
            return
        if self.change.pending:
            return  # the last command is being planned; the next message brings this one again
        live = self.session.planner.footsteps.request if walking else None
        if command_action(live if self.cmd_vel_walking else None, request) == CLOSE_THEN_WALK:
            # A turn in place ends at the yaw its commands asked for, and the walk of the new kind
            # starts where the feet close (as offline: ``tools/twist_walk.py``).
            self._close_cmd_vel_walk("the turn in place ends", then=request)
            self.cmd_vel_walking, self.cmd_vel_command, self.cmd_vel_replanned = True, command, now
            self.walk_goals.end("aborted", "superseded by cmd_vel")
            return
        # A change the walk cannot take at this step (its MPC has no solution from here, or the
        # step lifts off now) is retried a step later, the next message bringing the command
        # again; REJECTED when it is refused CMD_VEL_RETRIES steps in a row.
        report = not walking or self.cmd_vel_refusals + 1 >= CMD_VEL_RETRIES
        accepted = self._walk(request, quiet=walking and same, report=report)
        self.cmd_vel_replanned = now  # refused too: the next try is a step later, not every message
        self.cmd_vel_refusals = 0 if accepted or report else self.cmd_vel_refusals + 1
        if accepted:
            if request.in_place and (live is None or not live.in_place or not self.cmd_vel_walking):
                self.cmd_vel_turn_since = self.sim_time
            self.cmd_vel_walking, self.cmd_vel_command = True, command
            self.walk_goals.end("aborted", "superseded by cmd_vel")
            if note:
                self.get_logger().info(f"cmd_vel {note}", throttle_duration_sec=1.0)
                self.session.message += f" (cmd_vel {note})"

    def _close_cmd_vel_walk(self, reason: str, then: WalkRequest | None = None) -> None:
        """End a walk that ``cmd_vel`` drives: the feet close at its next step (a turn in place at
        the yaw its commands asked for); ``then``, a walk of another kind, starts from there."""
        self.cmd_vel_walking = False
        live = self.session.planner.footsteps.request if self.session.walking else None
        turned = None
        if live is not None and live.in_place:
            turned = self.cmd_vel_command.wz * (self.sim_time - self.cmd_vel_turn_since)
        close = CloseFeet(reason, turned, then)
        # A robot that does not wait: the closing walk is planned beside the cycle, as a change is
        # (in the cycle it held the robot's last command for 61-434 ms, measured). It supersedes a
        # change of the walk still being planned (the command it was for is over).
        if live is not None and not self._robot_waits() and self._needs_closing_plan(close):
            self.change.drop()
            self.change.ask(close, quiet=False, now_s=time.monotonic())
            return
        try:
            self.session.close_feet(reason, then=then, turned_rad=turned)
        except RequestError as exc:
            self.get_logger().warn(f"could not close the feet ({exc}); stopping at the next double support")
            self.session.halt(reason)
        self.publish_status()

    def _needs_closing_plan(self, close: CloseFeet) -> bool:
        try:
            return self.session.needs_closing_plan(close)
        except RequestError:  # the walk ended meanwhile: nothing to close
            return False

    def on_com_state(self, msg: ComState) -> None:
        self.last_state_wall = time.monotonic()
        if not self.have_state:
            self.have_state = True
            self.first_state_wall = min(self.first_state_wall, self.last_state_wall)
            self._recover_if_ready()
        if self.held is not None:
            self._start_held()
        if self.states_to_look_at > 0 and not self.plan_ahead:
            self.states_to_look_at -= 1
            self.plan_ahead = self._robot_waits()
        stamp = seconds_of(msg.header.stamp)
        state = self._state_of(msg)
        if state is not None:
            self.state = state
            if state.pelvis is not None:
                self.last_imu_wall = self.last_state_wall
                self._watch_for_a_fall(state.pelvis.tilt_rad, stamp)
        else:
            self.invalid_states += 1
        if stamp < self.last_stamp - 1e-9:
            self.get_logger().warn(
                f"the robot's time went back ({self.last_stamp:.3f} -> {stamp:.3f} s): a restarted robot"
            )
        elif stamp <= self.last_stamp + 1e-9:
            return  # the same state again (the bridge re-sends it while it waits)
        cycles = 1
        if math.isfinite(self.last_stamp) and stamp > self.last_stamp:
            period = stamp - self.last_stamp
            self.state_periods.add(period)
            # States were missed (a late robot loop, or this node fell behind and took the newest):
            # the plan follows the robot's time, not the count of states, and advances by as many
            # cycles as passed; the IK is solved once, for the last (GaitController.prepare).
            cycles = min(max(round(period / self.dt), 1), MAX_CATCH_UP)
            if not self.walked_last_cycle:  # a walk starts at its first cycle, not before
                cycles = 1
        self.last_stamp = stamp
        self.sim_time = stamp
        self.control_cycle(stamp + self.dt, periods=cycles)

    def _watch_for_a_fall(self, tilt_rad: float, stamp_s: float) -> None:
        """FAULT on a fallen robot (its plan walked on the ground helps nobody); commands again once
        its pelvis has stayed level for ``LEVEL_AGAIN_S`` (a tumbling robot passes level in flight)."""
        limit = self.config.control.fall_tilt_rad
        if self.fallen:
            if tilt_rad >= 0.5 * limit:
                self.level_since_s = math.inf
                return
            self.level_since_s = min(self.level_since_s, stamp_s)
            if stamp_s - self.level_since_s >= LEVEL_AGAIN_S:
                self.fallen = False
                self._recover_if_ready()
            return
        if tilt_rad > limit:
            self.fallen, self.level_since_s = True, math.inf
            self.falls += 1
            self._fault(f"the robot fell: the pelvis tilted {tilt_rad:.2f} rad (fall_tilt_rad {limit})")

    def _recover_if_ready(self) -> None:
        """Out of FAULT once nothing holds it: the COM state comes and the robot is not lying
        fallen (either alone, the COM state back or the pelvis level again, is not enough)."""
        if self.session.state == FAULT and self.have_state and not self.fallen:
            self.session.recover()
            self.publish_status()

    @staticmethod
    def _state_of(msg: ComState) -> Measurement | None:
        """The estimator's measurement of one cycle (None when not finite): the COM state, what it
        stands on, the pelvis IMU and the F/T wrenches."""
        com, vel = array_of(msg.position), array_of(msg.velocity)
        weights = {"left": float(msg.left_contact), "right": float(msg.right_contact)}
        soles = {"left": pose_arrays(msg.left_sole), "right": pose_arrays(msg.right_sole)}
        wrenches = {"left": wrench_array(msg.left_wrench), "right": wrench_array(msg.right_wrench)}
        values = [*com, *vel, *weights.values(), *(x for p, r in soles.values() for x in (*p, *r.ravel()))]
        values += [x for w in wrenches.values() for x in w]
        if not all(math.isfinite(v) for v in values):
            return None
        pelvis = pelvis_of(msg.pelvis_orientation, msg.pelvis_angular_velocity)
        if not any(weights.values()):  # nothing stands on the ground
            return Measurement(pelvis, com=com, com_velocity=vel)
        return Measurement(pelvis, com, vel, soles, weights, wrenches)

    def _measurement(self) -> Measurement:
        """This cycle's measurement: the estimator's newest."""
        return self.state if self.state is not None else Measurement()

    def on_zmp(self, msg) -> None:
        self.zmp_measured = np.array([msg.point.x, msg.point.y])

    # ----- the control cycle ------------------------------------------------------------------
    def control_cycle(self, t_command: float, periods: int = 1) -> None:
        """Finish the cycle planned after the last command with this state, send its command, and
        then plan the next one while the robot carries this one out (``_prepare_next``)."""
        start = time.perf_counter()
        try:
            cycle = self.controller.finish(self._prepared_for(periods), self._measurement())
        except IrfGaitError as exc:  # nothing returns garbage: stop walking, keep standing
            self._planner_failed(exc)
            return
        stamp = stamp_of(t_command)
        self._publish_joints(cycle, stamp)
        self.latency.add(time.perf_counter() - start)
        self.cycles_to_preview -= 1
        due = self.preview_on and (self.cycles_to_preview <= 0 or not self.walked_last_cycle)
        if due and self.pub_trajectory.get_subscription_count():  # made only for a hardware that plays it
            # After the command: the preview is not on the path from a state to its command.
            self.cycles_to_preview = self.preview_every
            preview = self.controller.preview(cycle)
            self.pub_trajectory.publish(trajectory_msg(self.controller.joint_names, preview, stamp))
        planned = cycle.planned
        if planned.walking and planned.output is not None:
            # Only for a listener (a monitor, a bag): made and sent unheard, it cost 0.2-0.5 ms of
            # each 4 ms cycle on the real-time path (its conversion and the DDS write).
            if self.pub_setpoint.get_subscription_count():
                self.pub_setpoint.publish(self._setpoint(planned, stamp))
            if self.zmp_measured is not None and planned.output.support != 0:
                error = float(np.linalg.norm(self.zmp_measured - planned.output.zmp))
                self.walk_goals.step_zmp_errors.append(error)
            self.walk_goals.feedback(int(planned.output.support))
        if planned.message:
            self.fallbacks += 1
            self.get_logger().warn(planned.message, throttle_duration_sec=1.0)
            self.session.message = planned.message
        self.walked_last_cycle = self.session.walking
        self._report_state()  # what planning this cycle changed (the walk's end), now it is sent
        self._prepare_next(on_time=periods == 1)
        elapsed = time.perf_counter() - start
        self.compute.add(elapsed)
        self.missed_deadlines += elapsed > self.dt

    def _prepared_for(self, periods: int) -> PreparedCycle:
        """This state's cycle up to its feedback: the one planned after the last command when the
        robot's time moved on one period since, as it does, and a new one otherwise. ``periods``
        > 1 (states were missed): that cycle's period passed unsent, and the plan moves on from it
        over the rest in one cycle, as the in-process loop does after a command hold."""
        prepared, self.prepared = self.prepared, None
        if prepared is not None and not prepared.planned.walking and self.session.walking:
            prepared = None  # a walk started since: a standstill's plan carried no state
        if prepared is None:
            return self._prepare(periods)
        if periods == 1:
            self.planned_ahead_cycles += 1
            return prepared
        return self._prepare(periods - 1)

    def _prepare_next(self, on_time: bool) -> None:
        """On a robot that waits for its commands (lock-step), plan the next cycle (MPC, IK,
        feedforward: all but the feedback, which needs the next state) while the robot carries
        this command out: a state then comes to its command through the feedback alone, and the
        walk runs that much faster (the demo's realtime factor, seven pairs of runs one after the
        other on a host whose speed wandered: higher in six, median 0.51 against 0.41).
        Only ``on_time`` (this state came one period after the last): behind the robot, a cycle
        planned ahead is stale when the next state comes, and is planned again.

        Not in real time on this 2-core machine: planned ahead, walks fell that did not before.
        In three processes, 60 s walks one after the other on one day, 9 of 12 fell, against 1 of
        5 planning each cycle when its state comes; bridge + ``irf_robot_stack``: 2 of 7 against
        0 of 3 (``docs/results.md``). Likely, not proven: the planning overlapped the simulated
        robot's physics step instead of filling the time the robot waits. With the MPC fed back
        on the measured COM, the plan needs the next state first and waits for it too."""
        if not (on_time and self.plan_ahead) or self.controller.needs_state_before_planning:
            return
        try:
            self.prepared = self._prepare(1)
        except IrfGaitError as exc:
            self._planner_failed(exc)

    def _prepare(self, periods: int) -> PreparedCycle:
        """``GaitController.prepare``, after taking over a change planned beside the cycle (once it
        is ready); a change given up at its first cycle is planned again or rejected."""
        if self.change.ready:
            self._take_change()
        prepared = self.controller.prepare(self._measurement(), periods)
        if self.session.refused_change:  # the change was given up at its first cycle
            reason, self.session.refused_change = self.session.refused_change, ""
            self._retry_or_reject(reason, retriable=True)
        return prepared

    def _planner_failed(self, exc: IrfGaitError) -> None:
        self._fault(f"planner failed mid-walk: {exc}")

    def _fault(self, reason: str) -> None:
        """Stop walking and keep standing: the cycle planned ahead is dropped with the walk."""
        self.prepared = None
        self.session.fault(reason)
        self.get_logger().error(self.session.message)
        self.publish_status()
        self.walk_goals.end("aborted", self.session.message)
        self.reported_state = self.session.state

    def _report_state(self) -> None:
        """Publish the status, and end the goal, when the session's state changed since the last
        cycle was planned."""
        if self.session.state == self.reported_state:
            return
        self.reported_state = self.session.state
        self.publish_status()
        if self.session.state != WALKING:
            self.walk_goals.end(*self.walk_goals.outcome())

    def _publish_joints(self, cycle: ControlCycle, stamp: Time) -> None:
        joints, msg = cycle.command.joints, self.command_msg  # one message, filled anew each cycle
        msg.position = joints.positions.tolist()
        msg.velocity = joints.velocities.tolist()
        msg.effort = joints.efforts.tolist()  # feedforward torque of the joint impedance servo
        msg.header.stamp = stamp
        self.pub_joints.publish(msg)

    def send_standing_until_state(self) -> None:
        """While the robot does not answer (before it starts, or after it was lost), offer it the
        standing command, stamped as a command for the robot's present (its clock's now plus one
        period): a lock-step robot steps for it, so a restarted one gets its time going."""
        if not self.have_state:
            planned = self.session.standing()
            cycle = ControlCycle(self.controller.standing_command(), planned)
            self._publish_joints(cycle, stamp_of(self.get_clock().now().nanoseconds * 1e-9 + self.dt))

    def _setpoint(self, planned, stamp: Time) -> GaitSetpoint:
        out, msg = planned.output, self.setpoint_msg  # one message, filled anew each cycle
        msg.header.stamp = stamp
        set_xyz(msg.com, [*out.com, planned.com[2]])
        set_xyz(msg.com_velocity, out.com_vel)
        set_xyz(msg.zmp, out.zmp)
        set_xyz(msg.zmp_irf, out.zmp_irf)
        set_sole_pose(msg.left_foot, *planned.soles["left"])
        set_sole_pose(msg.right_foot, *planned.soles["right"])
        msg.support = int(out.support)
        msg.alpha = float(out.alpha)
        msg.dzmp = float(out.dzmp)
        return msg

    # ----- status, faults, visualisation -------------------------------------------------------
    def watchdog(self) -> None:
        now = time.monotonic()
        gap, self.last_watchdog_wall = now - self.last_watchdog_wall, now
        if gap > 0.5 * self.com_timeout_s:
            # This node did not run either (its process held up: a machine stalled for a moment):
            # the silence is its own, not its input's, and the states that waited come next.
            self._busy_done()
            return
        if self.held_goal_canceled:
            self.held_goal_canceled = False
            self.walk_goals.end("canceled", "canceled before its walk started")
        if self.held is not None and now - self.held.since_s > HOLD_S:
            held, self.held = self.held, None
            reason = f"the robot took no command in {HOLD_S:.0f} s (stands by: do joint_commands reach it?)"
            self.get_logger().warn(f"rejected: {reason}")
            self.publish_status(override=(PlannerStatus.REJECTED, f"rejected: {reason}"))
            if held.goal:
                self.walk_goals.end("aborted", f"rejected: {reason}")
        if reason := self.change.overdue(now):
            self._retry_or_reject(reason, retriable=False)
        if self.cmd_vel_walking and self.session.walking and now - self.cmd_vel_last > self.cmd_vel_timeout_s:
            self._close_cmd_vel_walk(f"no cmd_vel for {now - self.cmd_vel_last:.2f} s")
        silent = now - self.last_state_wall
        if self.have_state and silent > self.com_timeout_s:
            self.have_state = False
            self.timeouts += 1
            if self.session.state != FAULT:
                self._fault(f"com_state silent for {silent:.2f} s (timeout {self.com_timeout_s} s)")

    def publish_status(self, override: tuple[int, str] | None = None) -> None:
        msg = PlannerStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        state, message = override or (self.session.state, self.session.message)
        if self.compute.count and override is None:
            p50, p99 = self.compute.percentiles_ms(50, 99)
            message += f" | cycle p50 {p50:.2f} ms, p99 {p99:.2f} ms"
        msg.state, msg.message, msg.steps_done = int(state), message[:1000], int(self.session.steps_done)
        self.pub_status.publish(msg)

    def publish_diagnostics(self) -> None:
        """Once a second: the control cycle, the MPC, and the inputs (estimator and IMU)."""
        self.plan_ahead = self._robot_waits()
        dt = self.dt
        on_time = self.state_periods.within()
        cycle_values: dict[str, object] = {"cycles": self.compute.count, "control period [ms]": dt * 1e3}
        cycle_values |= self.compute.figures("compute") | self.latency.figures("state to command")
        cycle_values |= self.state_periods.figures("state period")
        cycle_values |= {
            f"state period {k}": v for k, v in self.state_periods.on_target_since_start().items()
        }
        cycle_values["compute max, all [ms]"] = self.compute.max_s * 1e3
        cycle_values |= {
            "state periods within 0.5 ms [%]": 100 * on_time,
            "late state periods": self.state_periods.count - self.state_periods.on_target,
            "missed deadlines (compute > period)": self.missed_deadlines,
            "cycles planned ahead": self.planned_ahead_cycles,
        }
        late = on_time == on_time and on_time < 0.99
        cycle_level = WARN if late or self.missed_deadlines else OK
        cycle_message = "late cycles" if cycle_level == WARN else "ok"
        mpc_values = {"QP fallbacks": self.fallbacks, "state": STATE_NAMES[self.session.state]}
        mpc_level = WARN if self.fallbacks else OK
        now = time.monotonic()
        com_age, imu_age = now - self.last_state_wall, now - self.last_imu_wall
        input_values = {
            "com_state age [s]": com_age if self.have_state else float("inf"),
            "imu age [s]": imu_age,  # the IMU reading comes with com_state
            "com_state timeouts": self.timeouts,
            "falls (pelvis tilt)": self.falls,
            "com_state not finite": self.invalid_states,
            "estimator feet in contact": sum(w > 0.0 for w in (self.state.sole_forces or {}).values())
            if self.state is not None
            else 0,
        }
        stale = not self.have_state or imu_age > self.com_timeout_s
        input_level = ERROR if self.session.state == FAULT else WARN if stale else OK
        input_message = (
            "FAULT: " + self.session.message
            if self.session.state == FAULT
            else ("waiting for the estimator and the IMU" if stale else "ok")
        )
        self.diagnostics.publish(
            [
                status("irf_planner: control cycle", cycle_level, cycle_message, cycle_values),
                status("irf_planner: MPC", mpc_level, "fallbacks" if self.fallbacks else "ok", mpc_values),
                status("irf_planner: inputs (estimator, IMU)", input_level, input_message, input_values),
            ]
        )

    def publish_viz(self) -> None:
        planner = self.session.planner
        if planner is None or self.session.state != WALKING:
            return
        # Made only for a listener (RViz): built and serialized in the control cycle's thread, they
        # held it up 3 ms five times a second with nobody listening.
        stamp = stamp_of(self.sim_time)  # the robot's time
        if self.pub_path.get_subscription_count():
            self.pub_path.publish(self.viz.com_path(planner, stamp))
        if self.pub_markers.get_subscription_count():
            self.pub_markers.publish(self.viz.footprints(planner, stamp))

    def destroy_node(self) -> None:
        self.change.close()
        destroy_action_endpoints(self)  # the walk server
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(PlannerNode, args))


if __name__ == "__main__":
    main()

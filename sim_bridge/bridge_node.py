"""The `irf_sim_bridge` node: the simulated BHR-6 as a hardware interface on ROS 2 topics.

The robot (on ``sim.engine``: PyBullet, or MuJoCo) is set down at the bridge's start in its
default posture (``robot.kinematics.standing_command``: the standstill its controller also first
commands, with the static torques of its weight), soles on the floor, and settles there
(``RobotSimulator.place_and_settle``); it stands by, held there by its servos, and publishes its
sensors at the control rate, as a robot's hardware interface does before any controller is up,
until the first valid ``joint_commands`` comes; ``robot_standby`` (latched) says which: True until
then, False after. The bridge knows the robot description and the messages, nothing of the
controller.

Lock-step mode (default): the bridge owns time. Standing by, it steps once per control period of
wall time. From the first command on it publishes ``/clock`` and the robot's state, then waits;
each ``joint_commands`` message made for the present state (stamped one period after it, or not
stamped) is applied and the physics advances exactly one control period, so no cycle is dropped
whatever the machine's load; a command made for an earlier state (one in flight when the standby
ended: the first command ends it with a step) is held without a step. While it waits it re-sends
the last state every ``resend_period_s`` of wall time (a planner that starts later still gets the
handshake going).
Real-time mode: the physics steps every control period of the steady clock with the latest command,
in a deadline-scheduled loop (``spin``): the node sleeps until shortly before each deadline, serving
its subscriptions meanwhile, then waits out the rest and steps (an rclpy wall timer jitters by
several ms on a loaded machine). A deadline found already passed is counted as missed and the
schedule moves on to the next one; the physics catches up on the missed periods with the held
command, or its preview when stale (the world does not wait for a late controller), and the next
stamp shows the gap. Up to ``MAX_CATCH_UP`` periods: later than that, the bridge's own process was
held up (the machine stalled, whatever its priority), and the simulated world stands still for the
rest, as a simulator falling behind real time does; the stamps go on from where the physics is
(``/diagnostics``: world paused), so that the robot stack, which plans by them, never runs ahead of
the robot. Stamps
are the steady moment of each step; ``/diagnostics`` gives the commands' lag (a step's stamp minus
the stamp of the command it applies: 0 when the command came within the period it was made for,
as in lock-step). The node spins under SCHED_FIFO at ``rt_priority``
(``node_main``), above the estimator and the planner: on a machine shared with them it wakes on
time.

A command may come with a preview (``joint_trajectory``, trajectory_msgs/JointTrajectory stamped
as the command, whose first point it is): the plan's next commands, 40 ms apart (the planner makes
one every ``control.preview_period_s``). In real time, a step whose newest command is stale (made
for an earlier step: the controller is late or frozen) plays the newest preview at the step's time
instead, and holds its last point past its end, as ros2_control's joint_trajectory_controller plays
a trajectory by its own clock; ``/diagnostics`` counts the periods so played and the longest run
of them. Lock-step never plays one, and does not subscribe to them: there every step has its
command.

A command is a joint-impedance command (sensor_msgs/JointState): per joint the target angle, velocity
and feedforward torque, run by the simulated joint servos at every physics step. The bridge guards
the robot as a hardware interface does (``robot/limits.py``): a command past a joint's position,
velocity or effort limit by more than a small tolerance, not finite, or naming an unknown joint is
refused whole (a warning at most once a second), and the last valid command is kept. It publishes what
the robot's hardware measures, with the sensors' noise (``sim.yaml``): the encoders on
``joint_states``, the pelvis IMU (orientation, body-frame rate, specific force) on ``imu``, each
foot's F/T wrench on ``foot_wrench/<side>`` in the sole's own frame (``<side>_sole``: moment about
the sole centre, as the sensor gives it after its fixed transform) and the F/T ZMP on
``zmp_measured``. The COM state is the estimator's (``irf_state_estimator``): the simulator's
ground truth goes to ``ground_truth/com_state`` and ``ground_truth/pelvis``, for evaluation only.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections import Counter

import numpy as np
from geometry_msgs.msg import PointStamped, WrenchStamped
from irf_gait_msgs.msg import ComState
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory

from irf_gait_ros.config import BRIDGE_MODES, ENGINES, default_config_dir, load_terrain
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.robot.description import SIDES, actuated_joint_names, sole_frame
from irf_gait_ros.robot.interface import CommandPreview, JointCommand
from irf_gait_ros.robot.kinematics import standing_command
from irf_gait_ros.robot.limits import JointLimits
from irf_gait_ros.ros.common import (
    LATCHED,
    NEWEST,
    RELIABLE,
    preview_of,
    seconds_of,
    set_imu_reading,
    set_quaternion,
    set_wrench,
    set_xyz,
    stamp_of,
)
from irf_gait_ros.ros.diagnostics import (
    DIAGNOSTICS_PERIOD_S,
    OK,
    WARN,
    DiagnosticsPublisher,
    TimingStats,
    histogram_percentile,
    status,
)
from irf_gait_ros.ros.node_main import declare_rt_priority, spin_main
from irf_gait_ros.ros.params import describe, node_config
from sim_bridge.engines import make_simulator
from sim_bridge.hardware import SimSample

SECTIONS = ("robot", "mpc", "sim")  # mpc: its control period is the bridge's step
# Real-time loop: sleep (serving subscriptions) until this long before a deadline, then spin-wait.
# Short: the wait is a core's time lost to the robot's other processes (0.4 ms was a tenth of one on
# this 2-core machine), and a wake-up later than this still steps within 0.5 ms of the deadline.
SPIN_WAIT_S = 0.00015
# Callbacks run at most, without waiting, before a real-time step that had no time to serve them:
# a command, its preview, and room for what else came.
DRAIN_SPINS = 4
MAX_CATCH_UP = 5  # missed periods the physics catches up on at most
RESEND_PERIOD_S = 0.05  # lock-step: the waiting state is re-sent after this long (wall)
PERIOD_TOLERANCE_S = 0.0005  # a period within this of the control period counts as on time
# The lag histogram's last bin (control periods, 1 s): a planner that stops would otherwise add a
# bin per period for as long as it is gone. The lag's maximum is kept apart, exactly.
LAG_HISTOGRAM_LAST_BIN = 250


@dataclasses.dataclass
class SentMessages:
    """The messages the bridge sends every step, kept and filled anew for each (``common.set_xyz``:
    made anew, they cost a fifth of the step's publishing)."""

    joints: JointState
    wrenches: dict[str, WrenchStamped]
    imu: Imu
    clock: ClockMsg
    zmp: PointStamped
    true_com: ComState
    true_pelvis: Odometry

    @classmethod
    def made(cls, names: list[str], frame_id: str) -> SentMessages:
        wrenches = {side: WrenchStamped() for side in SIDES}
        for side, msg in wrenches.items():
            msg.header.frame_id = sole_frame(side)
        imu, zmp, true_com, true_pelvis = Imu(), PointStamped(), ComState(), Odometry()
        imu.header.frame_id = "pelvis"
        zmp.header.frame_id = true_com.header.frame_id = true_pelvis.header.frame_id = frame_id
        true_pelvis.child_frame_id = "pelvis"
        # The simulator's COM state carries the pelvis's attitude and rate: the same two messages.
        true_com.pelvis_orientation = true_pelvis.pose.pose.orientation
        true_com.pelvis_angular_velocity = true_pelvis.twist.twist.angular
        return cls(JointState(name=list(names)), wrenches, imu, ClockMsg(), zmp, true_com, true_pelvis)


class BridgeNode(Node):
    """Owns the simulated robot (PyBullet or MuJoCo); joint commands in, sensors (and the clock) out."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_sim_bridge", **kwargs)
        self.config = node_config(self, SECTIONS)
        self.mode = self.declare_parameter(
            "mode",
            "lockstep",
            ParameterDescriptor(description="lockstep (owns /clock) or realtime", read_only=True),
        ).value
        if self.mode not in BRIDGE_MODES:
            raise ConfigError(f"mode must be one of {', '.join(BRIDGE_MODES)}, got {self.mode!r}")
        # Lock-step: re-send the waiting state this often (wall time). A reading lost on the way
        # (the estimator keeps the newest of each; a stray packet on a sensor topic can push one
        # out) stalls the handshake until then. With 0.2 s, CI once saw the planner's 0.5 s
        # com_state watchdog fault a lock-step walk under bursts of bad packets; this is the
        # likely cause, not a proven one.
        self.resend_period_s = self.declare_parameter("resend_period_s", RESEND_PERIOD_S).value
        declare_rt_priority(self)
        self.gui = bool(self.declare_parameter("gui", False).value)
        self.frame_id = self.declare_parameter("frame_id", "world").value
        engine = self.declare_parameter(
            "engine",
            self.config.sim.engine,
            ParameterDescriptor(description=f"physics engine: {', '.join(ENGINES)}", read_only=True),
        ).value
        if engine not in ENGINES:
            raise ConfigError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
        self.config = dataclasses.replace(
            self.config, sim=dataclasses.replace(self.config.sim, engine=engine)
        )
        terrain = self.declare_parameter(
            "terrain",
            "",
            ParameterDescriptor(
                description="a floor that is not flat, e.g. config/terrain/step_up.yaml ('': flat)",
                read_only=True,
            ),
        ).value
        if terrain:
            self.config = dataclasses.replace(self.config, terrain=load_terrain(terrain))
        self.robot = make_simulator(self.config, gui=self.gui)
        self.names = actuated_joint_names()
        # The joint-impedance command held until the next joint_commands: angle, velocity, torque;
        # until the first, the default standstill (the robot stands by in it).
        hold = standing_command(self.config)
        self.targets, self.target_velocities, self.efforts = hold.positions, hold.velocities, hold.efforts
        self.index = {name: i for i, name in enumerate(self.names)}
        self.limits = JointLimits.of(self.config)
        self.refused = 0  # joint_commands refused (past a limit, not finite, malformed)
        if self.mode == "lockstep":  # the bridge is the clock: its stamps are its sim time
            self.pub_clock = self.create_publisher(ClockMsg, "/clock", 10)
        self.pub_joints = self.create_publisher(JointState, "joint_states", RELIABLE)
        self.pub_zmp = self.create_publisher(PointStamped, "zmp_measured", RELIABLE)
        self.pub_imu = self.create_publisher(Imu, "imu", RELIABLE)
        self.pub_wrench = {
            s: self.create_publisher(WrenchStamped, f"foot_wrench/{s}", RELIABLE) for s in SIDES
        }
        self.pub_true_com = self.create_publisher(ComState, "ground_truth/com_state", RELIABLE)
        self.pub_true_pelvis = self.create_publisher(Odometry, "ground_truth/pelvis", RELIABLE)
        self.sent = SentMessages.made(self.names, self.frame_id)
        # The newest command only, as a hardware interface applies it: with a queue (depth 10), a
        # bridge whose physics step had filled the period took one queued command per spin, and in
        # real time it applied commands 50-100 ms old for seconds on end while fresh ones waited
        # behind them (the planner on time, the robot falling). In lock-step one command comes per
        # state, so nothing is dropped.
        self.create_subscription(JointState, "joint_commands", self.on_command, NEWEST)
        # Its mode, latched, as a robot's hardware reports it: True while it stands by in its default
        # posture (no valid command taken yet), False from the first on. A controller that walks on
        # the states of a robot standing by walks alone: in lock-step the standby's states come by
        # the wall clock, and a planner whose commands were not yet matched (DDS discovery: once
        # 1.8 s after its first) walked a step of its plan in them, and the robot joined mid-step.
        self.pub_standby = self.create_publisher(Bool, "robot_standby", LATCHED)
        if self.mode == "realtime":  # lock-step never plays a preview: every step has its command
            self.create_subscription(JointTrajectory, "joint_trajectory", self.on_trajectory, NEWEST)
        # The newest command's preview (real time): its start stamp (that of its command) and its
        # points, each within the joints' limits; periods played from one, and the longest run.
        self.preview: tuple[float, CommandPreview] | None = None
        self.refused_previews = 0
        self.preview_periods = 0
        self.preview_run = 0
        self.preview_longest = 0
        self.commands_since_step = 0  # commands come since the last step (a run of stale ones ends)
        self.commands_taken = 0  # joint_commands and joint_trajectory messages taken, valid or not
        # The simulator's truth, for evaluation in /diagnostics: the lowest COM height so far and
        # the stamp of the first state below the fall height (sim.fall_height_m).
        self.lowest_com_m: float | None = None
        self.fell_at_s: float | None = None
        self.steps = 0
        self.paused_s = 0.0  # real time: the simulated world stood still this long (spin)
        self.last_publish_wall = time.monotonic()
        # Wall time between two steps (the loop's real rhythm, whatever the stamps say).
        self.periods = TimingStats(target_s=self.config.mpc.control_period_s, tolerance_s=PERIOD_TOLERANCE_S)
        self.step_times = TimingStats()  # physics step and publishing, wall
        self.physics_times = TimingStats()  # of which the physics (the command applied, one period)
        # How late the commands are: the stamp of the state a step ends in minus that of the command
        # it applies (the controller stamps a command with its state's stamp plus one period): 0 in
        # lock-step, and in real time when the command came within the period it was made for.
        self.command_lags = TimingStats()
        # And over the whole run, in control periods (real time: the stamps are on the loop's ticks).
        self.lag_periods: Counter[int] = Counter()
        self.command_stamp_s: float | None = None
        self.missed_deadlines = 0
        self.last_step_wall: float | None = None
        self.tick_ros_s: float | None = None  # real time: the scheduled instant of this step (ROS clock)
        self.diagnostics = DiagnosticsPublisher(self)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Standing by until the first valid command: set down in the default posture, held there.
        self.standby = True
        self.pub_standby.publish(Bool(data=True))
        self.sample = self.robot.place_and_settle(self._command())
        self.wall_start = time.perf_counter()
        self.standby_timer = None
        if self.mode == "lockstep":
            self.create_timer(self.resend_period_s, self.resend, clock=steady)
            self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics, clock=steady)
            self.standby_timer = self.create_timer(
                self.config.mpc.control_period_s, self.standby_step, clock=steady
            )
        self.publish(self.sample)
        # Real time: the loop publishes them right after a step, where the period has the most
        # slack (a timer's callback could fall just before a deadline and make the step late).
        self.next_diagnostics_s = time.perf_counter() + DIAGNOSTICS_PERIOD_S
        self.get_logger().info(
            f"mode {self.mode}; standing by in the default posture until the first joint_commands; "
            "loaded configuration from "
            f"{default_config_dir()}:\n" + describe(self.config, SECTIONS)
        )

    def _command(self) -> JointCommand:
        return JointCommand(self.targets, self.target_velocities, self.efforts)

    def _apply(self) -> None:
        self.robot.command_arrays(self.targets, self.target_velocities, self.efforts)

    def on_command(self, msg: JointState) -> None:
        """Position (rad) and, when given, velocity (rad/s) and feedforward effort (N m) per joint.

        Joints not named keep their command; velocity and effort are optional (empty: zero), as in
        sensor_msgs/JointState. A refused command changes nothing (``_refusal``).
        """
        self.commands_taken += 1
        refused = self._refusal(msg)
        if refused:
            # The hardware keeps its last valid command (and, in lock-step, time goes on with it).
            self.get_logger().warn(f"joint_commands refused: {refused}", throttle_duration_sec=1.0)
            self.refused += 1
            if self.mode == "lockstep" and not self.standby:
                self.step_once()
            return
        stamp_s = seconds_of(msg.header.stamp)
        self.command_stamp_s = stamp_s if stamp_s > 0.0 else None
        self.commands_since_step += 1
        first, self.standby = self.standby, False
        if first:
            self.pub_standby.publish(Bool(data=False))
        if first and self.standby_timer is not None:  # the robot leaves its default posture for it
            self.standby_timer.cancel()
        if self.mode == "lockstep" and (
            first
            or self.command_stamp_s is None
            or self.command_stamp_s > self.sample.t + 0.5 * self.robot.dt
        ):
            self.step_once()

    def on_trajectory(self, msg: JointTrajectory) -> None:
        """The preview of a command (``joint_trajectory``, stamped as the command it begins with):
        kept, in real time, to play while no newer command comes. Refused whole (and the older one
        kept) when malformed or a point is past a limit by more than the tolerance, as a command."""
        self.commands_taken += 1
        parsed = preview_of(msg, self.names)
        if not isinstance(parsed, str):
            start_s, preview = parsed
            guarded = [self.limits.guard(c) for c in preview.commands]
            refusal = next((reason for c, reason in guarded if c is None), "")
            if not refusal:
                commands = tuple(c for c, _ in guarded)
                self.preview = (start_s, CommandPreview(preview.times_s, commands))
                return
            parsed = f"a point: {refusal}"
        self.get_logger().warn(f"joint_trajectory refused: {parsed}", throttle_duration_sec=1.0)
        self.refused_previews += 1

    def _command_for(self, step_stamp_s: float | None) -> JointCommand | None:
        """Real time: the command of the step ending at ``step_stamp_s`` taken from the newest
        command's preview when that command is stale (made for an earlier step: a late or frozen
        controller), as ros2_control's joint_trajectory_controller samples its trajectory by its
        own clock; past the preview's end its last point is held. None: the held command applies."""
        if self.mode != "realtime" or self.preview is None or None in (step_stamp_s, self.command_stamp_s):
            return None
        start_s, preview = self.preview
        if step_stamp_s - self.command_stamp_s < 0.5 * self.robot.dt or start_s > self.command_stamp_s + 1e-6:
            return None  # the command is fresh, or the preview is of a command not come yet
        return preview.command_at(step_stamp_s - start_s)

    def _refusal(self, msg: JointState) -> str:
        """Take ``msg`` as the held command, clamped into the joints' limits (``robot/limits.py``),
        or return why it is refused: lengths that differ, an unknown joint, a value that is not
        finite or past a limit by more than the tolerance."""
        n = len(msg.name)
        if len(msg.position) != n or len(msg.velocity) not in (0, n) or len(msg.effort) not in (0, n):
            return "names, positions, velocities, efforts differ in length"
        unknown = [name for name in msg.name if name not in self.index]
        if unknown:
            return f"unknown joint {unknown[0]!r}"
        # The named joints take the message's values (as arrays, not joint by joint), the rest keep
        # theirs; a name given twice takes its last value.
        named = [self.index[name] for name in msg.name]
        positions, velocities, efforts = (
            self.targets.copy(),
            self.target_velocities.copy(),
            self.efforts.copy(),
        )
        positions[named] = np.asarray(msg.position, float)
        velocities[named] = np.asarray(msg.velocity, float) if len(msg.velocity) else 0.0
        efforts[named] = np.asarray(msg.effort, float) if len(msg.effort) else 0.0
        guarded, reason = self.limits.guard(JointCommand(positions, velocities, efforts))
        if guarded is None:
            return reason
        self.targets, self.target_velocities, self.efforts = (
            guarded.positions,
            guarded.velocities,
            guarded.efforts,
        )
        return ""

    def _apply_at(self, step_stamp_s: float | None) -> None:
        """Command the step ending at ``step_stamp_s``: the held command, or, when it is stale, its
        preview's (``_command_for``), counted; the commands since the last step are then zero."""
        played = self._command_for(step_stamp_s)
        if played is None:
            self._apply()
            self.preview_run = 0
        else:
            self.robot.command_arrays(played.positions, played.velocities, played.efforts)
            self.preview_periods += 1
            # The run: periods played since the last command came (a late command, one period
            # old, starts a run of one; a frozen controller, a long one).
            self.preview_run = 1 if self.commands_since_step else self.preview_run + 1
            self.preview_longest = max(self.preview_longest, self.preview_run)
        self.commands_since_step = 0

    def standby_step(self) -> None:
        """Lock-step, standing by: a step per control period of wall time until the first command,
        and not one after it (an executor may still run a timer it found ready in the same wait as
        that command, which cancelled it). The states the standby published and that are in flight
        when the first command comes may skip one in the robot stack: harmless while it stands."""
        if self.standby:
            self.step_once()

    def step_once(self) -> None:
        start = time.perf_counter()
        if self.last_step_wall is not None:
            self.periods.add(start - self.last_step_wall)
        self.last_step_wall = start
        self._apply_at(self.tick_ros_s)
        self.sample = self.robot.advance()
        self.physics_times.add(time.perf_counter() - start)
        self.steps += 1
        step_stamp_s = self._stamp_s(self.sample)
        if self.command_stamp_s is not None and step_stamp_s is not None:
            lag = max(step_stamp_s - self.command_stamp_s, 0.0)
            self.command_lags.add(lag)
            self.lag_periods[min(round(lag / self.robot.dt), LAG_HISTOGRAM_LAST_BIN)] += 1
        self.publish(self.sample)
        self.step_times.add(time.perf_counter() - start)

    def spin(self, executor, stop) -> None:
        """The node's loop (``node_main.spin_main``): the executor alone in lock-step; in real time,
        one physics step per control period at deadlines of the steady clock."""
        if self.mode == "lockstep":
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
            return
        period = self.config.mpc.control_period_s
        deadline = time.perf_counter() + period
        # The schedule on the ROS clock: its offset from the steady counter, taken once.
        ros_minus_counter = self.get_clock().now().nanoseconds * 1e-9 - time.perf_counter()
        while not stop.is_set():
            # Serve commands until shortly before the deadline, then wait out the rest exactly.
            served = False
            while (left := deadline - time.perf_counter()) > SPIN_WAIT_S:
                executor.spin_once(timeout_sec=left - SPIN_WAIT_S)
                served = True
            if not served:
                # The step before filled the period: what came is taken now, late as it is (with no
                # time to serve, the robot went on old commands for 70-200 ms while the planner's
                # fresh ones waited), until nothing more came (an empty spin costs 0.09 ms).
                for _ in range(DRAIN_SPINS):
                    taken = self.commands_taken
                    executor.spin_once(timeout_sec=0.0)
                    if self.commands_taken == taken:
                        break
            while time.perf_counter() < deadline:
                pass
            late = math.floor((time.perf_counter() - deadline) / period)
            if late > 0:  # whole periods passed since this deadline (a step or a callback ran long)
                # The world does not wait: the physics catches up on them with the command each
                # would have had (the held one, or its preview's when stale), as time goes on for
                # a real robot, and the next state's stamp says how much passed.
                self.missed_deadlines += late
                caught_up = min(late, MAX_CATCH_UP)
                for i in range(caught_up):
                    self._apply_at(deadline + (i + 1) * period + ros_minus_counter)
                    self.robot.advance()
                # Later than that, this process itself was held up (the machine stalled): the
                # simulated world stood still meanwhile, and its stamps go on from where it
                # stopped, so that they count only the time the physics went through.
                paused = (late - caught_up) * period
                ros_minus_counter -= paused
                self.paused_s += paused
                deadline += late * period
            self.tick_ros_s = deadline + period + ros_minus_counter  # the state after the step
            self.step_once()
            if time.perf_counter() >= self.next_diagnostics_s:
                self.next_diagnostics_s += DIAGNOSTICS_PERIOD_S
                self.publish_diagnostics()
            deadline += period

    def resend(self) -> None:
        """Lock-step, waiting for a command: the last state again. Not while standing by, whose
        timer steps and publishes a new state every period: a re-send there (the timer held up past
        ``resend_period_s`` on a loaded host) put two states of one stamp in the stream."""
        if self.standby:
            return
        if time.monotonic() - self.last_publish_wall > self.resend_period_s:
            self.publish(self.sample)

    def publish_diagnostics(self) -> None:
        values: dict[str, object] = {"mode": self.mode, "steps": self.steps}
        values |= self.periods.figures("period") | self.step_times.figures("step")
        values |= self.physics_times.figures("step's physics")
        values |= self.command_lags.figures("command lag")
        values |= {f"period {k}": v for k, v in self.periods.on_target_since_start().items()}
        values |= self._lag_percentiles()
        on_time = self.periods.within()
        values |= {
            "periods within 0.5 ms [%]": 100 * on_time,
            "missed deadlines": self.missed_deadlines,
            # Past MAX_CATCH_UP missed periods at once, the simulated world stood still (spin).
            "world paused [s]": round(self.paused_s, 3),
            "refused joint_commands": self.refused,
            "refused joint_trajectory": self.refused_previews,
            "periods played from a preview": self.preview_periods,
            "longest preview run [periods]": self.preview_longest,
            "realtime factor": self.realtime_factor,
            "lowest COM height (truth) [m]": self.lowest_com_m if self.lowest_com_m is not None else math.nan,
            # In full: a stamp in real time is the clock's (1.8e9 s), past /diagnostics' 4 digits.
            "fell at (stamp) [s]": f"{self.fell_at_s:.3f}" if self.fell_at_s is not None else "nan",
        }
        late = self.mode == "realtime" and on_time == on_time and on_time < 0.99
        level, message = (WARN, "periods off the control period") if late else (OK, "ok")
        if self.standby:
            level, message = OK, "standing by in the default posture: no joint_commands yet"
        loop = status("irf_sim_bridge: hardware loop", level, message, values, "bhr6_sim")
        self.diagnostics.publish([loop])

    def _lag_percentiles(self) -> dict[str, float]:
        """The commands' lag over the whole run: p50, p99 and max (ms, whole control periods)."""
        if not self.lag_periods:
            return {}
        lags, period_ms = self.lag_periods, self.robot.dt * 1e3
        return {
            "command lag p50, all [ms]": histogram_percentile(lags, 0.5) * period_ms,
            "command lag p99, all [ms]": histogram_percentile(lags, 0.99) * period_ms,
            "command lag max, all [ms]": round(self.command_lags.max_s / self.robot.dt) * period_ms,
            "command lag histogram [periods:count]": " ".join(f"{k}:{lags[k]}" for k in sorted(lags)),
        }

    def _stamp_s(self, sample: SimSample) -> float | None:
        """The stamp (s) of ``sample``. Lock-step: sim time. Real time: the scheduled end of the step
        on the node's clock, which the physics reaches exactly (missed periods are caught up): a
        hardware loop stamps its samples by its own tick, and the planner advances its plan by the
        stamps; the loop's real wake-up jitter is measured apart (``periods``, in /diagnostics).
        None in real time before the first tick (the placement: stamped with the clock's now)."""
        return sample.t if self.mode == "lockstep" else self.tick_ros_s

    def publish(self, sample: SimSample) -> None:
        self.last_publish_wall = time.monotonic()
        stamp_s = self._stamp_s(sample)
        stamp = stamp_of(stamp_s) if stamp_s is not None else self.get_clock().now().to_msg()
        sensors, sent = sample.sensors, self.sent
        if self.lowest_com_m is None or sample.com[2] < self.lowest_com_m:
            self.lowest_com_m = float(sample.com[2])
            if self.lowest_com_m < self.config.sim.fall_height_m and self.fell_at_s is None:
                self.fell_at_s = stamp_s
        for side in SIDES:
            msg = sent.wrenches[side]
            msg.header.stamp = stamp
            set_wrench(msg.wrench, sensors.foot_wrenches[side])
            self.pub_wrench[side].publish(msg)
        sent.imu.header.stamp = stamp
        set_imu_reading(sent.imu, sensors.imu)
        self.pub_imu.publish(sent.imu)
        joints = sent.joints
        joints.header.stamp = stamp
        joints.position = sensors.joint_positions.tolist()
        joints.velocity = sensors.joint_velocities.tolist()
        joints.effort = sensors.joint_efforts.tolist()
        self.pub_joints.publish(joints)  # the robot stack's cycle starts when its four readings are in
        if self.mode == "lockstep":  # after the readings: the robot stack needs them, not the clock
            sent.clock.clock = stamp
            self.pub_clock.publish(sent.clock)
        # For monitors, after the readings: made while the robot stack estimates on the other core
        # (before them, they held up its cycle in lock-step).
        if sample.zmp is not None:
            sent.zmp.header.stamp = stamp
            set_xyz(sent.zmp.point, sample.zmp)
            self.pub_zmp.publish(sent.zmp)
        truth_com, truth_pelvis = (
            p.get_subscription_count() for p in (self.pub_true_com, self.pub_true_pelvis)
        )
        if truth_com or truth_pelvis:
            pelvis = sent.true_pelvis
            pelvis.header.stamp = stamp
            set_xyz(pelvis.pose.pose.position, sample.base_pos)
            set_quaternion(pelvis.pose.pose.orientation, sample.pelvis.rotation)
            set_xyz(pelvis.twist.twist.angular, sample.pelvis.rotation.T @ sample.pelvis.angular_velocity)
        if truth_com:
            com = sent.true_com
            com.header.stamp = stamp
            set_xyz(com.position, sample.com)
            set_xyz(com.velocity, sample.com_vel)
            self.pub_true_com.publish(com)
        if truth_pelvis:
            self.pub_true_pelvis.publish(pelvis)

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

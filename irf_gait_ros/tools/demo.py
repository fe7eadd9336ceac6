"""`make demo` / `irf-gait demo`: the robot's three nodes over ROS 2, a scripted walk sent over topics.

The sequence (a right turn at 2 km/h on r_c = 0.67 m, a straight walk, a left turn at 1 km/h on
r_c = 1.06 m) is published as TurnCommands by a script node that waits for each walk's DONE; the
PyBullet bridge (the hardware), the state estimator and the planner run as processes (their logs
go to ``<out>/logs``).

Two modes (``--mode``, the bridge's): ``lockstep`` (the default of ``irf-gait demo``), the bridge
waits for each command and owns the clock, so the walks' figures do not depend on the machine's
load and the realtime factor is what the chain computes in a period (0.6-1.2 on two cores with the
bag); ``realtime`` (``make demo``), the bridge steps on its steady 4 ms clock as hardware does, the
world does not wait, and the summary says whether the robot's loop and the commands kept the
period (the bridge's /diagnostics: periods on time, missed deadlines, command lag).

Two layouts (``--layout``): ``stack`` (the default), the bridge in its process and the estimator
and planner composed in another (``irf_robot_stack``: the same two nodes, the estimate handed to
the planner in the process, as a component container does, and still published on
``com_state``); ``three-processes``, each node in its own: in lock-step the chain is sequential,
so a process of its own for the estimator only adds a DDS hop (``docs/results.md``). The script
and the bag recorder run in this process on rclpy's EventsExecutor. Each walk starts where the
estimator puts the robot (re-anchoring). At the end: plots, summary.md and summary.json under the
output folder.
"""

from __future__ import annotations

import json
import math
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from irf_gait_ros.config import BRIDGE_MODES, Config, load_config
from irf_gait_ros.control.on_plan import zmp_on_plan
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.azr import foot_rectangle
from irf_gait_ros.planning.irf_frame import ReferencePath
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.ros.common import LATCHED, RECORDING, RELIABLE, array_of, seconds_of, wrench_array, yaw_of
from irf_gait_ros.ros.recorder import BagRecorder
from irf_gait_ros.tools.metrics import fall_reason, to_irf_batch, zmp_errors

SEQUENCE = [
    (
        "right turn, 2 km/h, r_c 0.67 m",
        TurnCommand(steps=8, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1),
    ),
    (
        "straight, 2 km/h",
        TurnCommand(steps=6, step_length=0.33, step_duration=0.6, radius=math.inf, direction=1),
    ),
    (
        "left turn, 1 km/h, r_c 1.06 m",
        TurnCommand(steps=6, step_length=0.33, step_duration=1.2, radius=1.06, direction=1),
    ),
]


@dataclass
class WalkRecord:
    name: str
    t: list[float] = field(default_factory=list)
    zmp_ref: list[list[float]] = field(default_factory=list)
    zmp_ref_irf: list[list[float]] = field(default_factory=list)
    alpha: list[float] = field(default_factory=list)
    zmp_meas: list[list[float]] = field(default_factory=list)  # world, as zmp_measured gives it
    zmp_on_plan: list[list[float]] = field(default_factory=list)  # the F/T ZMP placed on the plan
    soles: list[dict] = field(default_factory=list)  # each setpoint's planned soles (pose, yaw)
    accepted: str = ""  # the planner's status when it accepted the walk
    com_est: dict[float, list[float]] = field(default_factory=dict)  # stamp -> the estimator's COM
    com_true: dict[float, list[float]] = field(default_factory=dict)  # stamp -> the simulator's
    com: list[list[float]] = field(default_factory=list)
    steps_done: int = 0
    fell: bool = False
    fall_reason: str = ""
    status: str = ""
    kappa: float = 0.0  # the walk's curvature (1/m, + left), as commanded
    path: ReferencePath | None = None  # the walk's IRF: from its standstill, where its first setpoint stands
    footprints: dict[tuple[str, int, int], tuple[float, float, float]] = field(default_factory=dict)


def _ms(seconds: float) -> int:
    """A stamp as the key of its control cycle (ms: the cycles are 4 ms apart)."""
    return round(seconds * 1e3)


# The topics the script judges a walk by, kept as they travel (raw CDR bytes) and read after the
# walks (``DemoScript.replay``): turned into Python messages as they came (rclpy's conversion: 60-100
# us for a ComState or an Odometry), the five of them took a sixth of the machine from the robot.
KEPT_RAW = {
    "gait_setpoint": GaitSetpoint,
    "zmp_measured": PointStamped,
    "ground_truth/pelvis": Odometry,
    "com_state": ComState,
    "ground_truth/com_state": ComState,
}


@dataclass
class Kept:
    """A message kept raw: its topic, the walk it came in (index into ``records``, -1: none yet),
    whether that walk was under way (the planner WALKING it), and its CDR bytes."""

    topic: str
    walk: int
    walking: bool
    data: bytes


class DemoScript:
    """The user: publishes the sequence and records what comes back.

    The planner's status and ``/diagnostics`` are read as they come (they steer the script); the
    topics of ``KEPT_RAW`` are kept raw with the walk they came in, and read after it
    (``replay``). With a bag recorder in this process (``recorder``), the script takes them from
    the recorder's own subscriptions instead of a second one per topic."""

    def __init__(self, context: Context, config: Config, recorder: BagRecorder | None = None) -> None:
        self.config = config
        self.node = Node("demo_script", context=context)
        self.pub = self.node.create_publisher(TurnCommand, "turn_command", RELIABLE)
        self.node.create_subscription(PlannerStatus, "planner_status", self.on_status, LATCHED)
        self.kept: list[Kept] = []
        for topic, message_type in KEPT_RAW.items():
            if recorder is not None:
                recorder.tap(topic, lambda data, t=topic: self.keep(t, data))
            else:
                self.node.create_subscription(
                    message_type,
                    topic,
                    lambda data, t=topic: self.keep(t, data),
                    RECORDING,
                    raw=True,
                )
        self.records: list[WalkRecord] = []
        self.state, self.message, self.steps_done = PlannerStatus.IDLE, "", 0
        self.robot_answered = False  # a zmp_measured came: the robot is up
        # The readings by their stamp (ms), paired with the setpoint of the command made from them
        # when a walk ends (``pair_readings``): this process, beside the robot's, takes its
        # messages late at times, and topic by topic in no set order.
        self.zmp_by_stamp: dict[int, list[float]] = {}
        self.wrenches_by_stamp: dict[int, dict[str, np.ndarray]] = {}  # in each sole's frame
        self.period_ms = _ms(config.mpc.control_period_s)
        self.last_pelvis: bytes | None = None  # the newest ground_truth/pelvis, read for the log
        self.planner_cycle: dict[str, str] = {}  # the planner's /diagnostics: its control cycle
        self.robot_loop: dict[str, str] = {}  # the bridge's: its hardware loop
        # The first and the newest com_state with their wall time (perf_counter): the realtime factor.
        self.first_state: tuple[bytes, float] | None = None
        self.last_state: tuple[bytes, float] | None = None
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, RELIABLE)

    @property
    def current(self) -> WalkRecord | None:
        return self.records[-1] if self.records else None

    def keep(self, topic: str, data: bytes) -> None:
        """A message of ``KEPT_RAW``, kept with the walk it came in (nothing is made of it now)."""
        self.kept.append(Kept(topic, len(self.records) - 1, self.state == PlannerStatus.WALKING, data))
        if topic == "zmp_measured":
            self.robot_answered = True
        elif topic == "ground_truth/pelvis":
            self.last_pelvis = data
        elif topic == "com_state":
            self.last_state = (data, time.perf_counter())
            if self.first_state is None:
                self.first_state = self.last_state

    def replay(self, topics: tuple[str, ...] = tuple(KEPT_RAW)) -> None:
        """Read the kept messages of ``topics``, in the order they came, as they would have been
        read then (each with its walk, and whether it was under way); they are kept no more."""
        handlers = {
            "gait_setpoint": self.on_setpoint,
            "zmp_measured": self.on_zmp,
            "ground_truth/pelvis": self.on_pelvis,
            "com_state": lambda rec, walking, msg: self.on_com(rec, walking, msg, "com_est"),
            "ground_truth/com_state": lambda rec, walking, msg: self.on_com(rec, walking, msg, "com_true"),
        }
        left = []
        for kept in self.kept:
            if kept.topic not in topics:
                left.append(kept)
                continue
            rec = self.records[kept.walk] if kept.walk >= 0 else None
            handlers[kept.topic](rec, kept.walking, deserialize_message(kept.data, KEPT_RAW[kept.topic]))
        self.kept = left

    def on_status(self, msg: PlannerStatus) -> None:
        self.state, self.message, self.steps_done = msg.state, msg.message, msg.steps_done
        if self.current is not None:
            self.current.steps_done, self.current.status = msg.steps_done, msg.message
            if msg.state == PlannerStatus.WALKING and not self.current.accepted:
                self.current.accepted = msg.message.split(" | ")[0]

    def on_setpoint(self, rec: WalkRecord | None, walking: bool, msg: GaitSetpoint) -> None:
        if rec is None or not walking:
            return  # before this walk was accepted: a late setpoint of the walk before
        if rec.path is None:  # the walk's IRF starts at its standstill's feet (footsteps.plan_footsteps)
            left, right = array_of(msg.left_foot.position), array_of(msg.right_foot.position)
            middle = 0.5 * (left[:2] + right[:2])
            rec.path = ReferencePath.constant(rec.kappa, middle, yaw_of(msg.left_foot.orientation))
        rec.t.append(seconds_of(msg.header.stamp))
        rec.zmp_ref.append([msg.zmp.x, msg.zmp.y])
        rec.zmp_ref_irf.append([msg.zmp_irf.x, msg.zmp_irf.y])
        rec.alpha.append(msg.alpha)
        soles = {
            "left": (array_of(msg.left_foot.position), yaw_of(msg.left_foot.orientation)),
            "right": (array_of(msg.right_foot.position), yaw_of(msg.right_foot.orientation)),
        }
        for side, (position, yaw) in soles.items():  # the stance soles: the walk's footprints
            if msg.support in (
                GaitSetpoint.DOUBLE,
                GaitSetpoint.LEFT if side == "left" else GaitSetpoint.RIGHT,
            ):
                key = (side, round(position[0] * 200), round(position[1] * 200))  # one per 5 mm
                rec.footprints.setdefault(key, (float(position[0]), float(position[1]), yaw))
        rec.soles.append(soles)
        rec.com.append([msg.com.x, msg.com.y])

    def pair_readings(self, rec: WalkRecord) -> None:
        """Each setpoint (stamped as its command: its state's stamp plus one period) with the
        measured ZMP and the F/T wrenches of that state; NaN where a reading did not come."""
        nan = [math.nan, math.nan]
        rec.zmp_meas, rec.zmp_on_plan = [], []
        for t, soles in zip(rec.t, rec.soles, strict=True):
            state_ms = _ms(t) - self.period_ms
            rec.zmp_meas.append(self.zmp_by_stamp.get(state_ms, nan))
            wrenches = self.wrenches_by_stamp.get(state_ms, {})
            placed = zmp_on_plan(wrenches, soles) if len(wrenches) == len(SIDES) else None
            rec.zmp_on_plan.append(list(placed) if placed is not None else nan)

    @property
    def sim_time_s(self) -> float:
        """The robot's time (s) from its first com_state to its newest (0 before the first): sim
        time in lock-step, the hardware loop's clock in real time."""
        return self._stamp_s(self.last_state) - self.first_stamp_s

    @property
    def first_stamp_s(self) -> float:
        """The stamp (s) of the robot's first com_state (0 before it): the demo's plots start there."""
        return self._stamp_s(self.first_state)

    @property
    def realtime_factor(self) -> float:
        """Sim time over wall time since the robot's first state."""
        if self.first_state is None or self.last_state is None or self.last_state[1] <= self.first_state[1]:
            return math.nan
        return self.sim_time_s / (self.last_state[1] - self.first_state[1])

    @staticmethod
    def _stamp_s(kept: tuple[bytes, float] | None) -> float:
        return seconds_of(deserialize_message(kept[0], ComState).header.stamp) if kept else 0.0

    @property
    def com_z(self) -> float:
        """The pelvis height (m, ground truth) of the newest ground_truth/pelvis, for the log."""
        if self.last_pelvis is None:
            return math.nan
        return deserialize_message(self.last_pelvis, Odometry).pose.pose.position.z

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == "irf_planner: control cycle":
                self.planner_cycle = {v.key: v.value for v in s.values}
            elif s.name == "irf_sim_bridge: hardware loop":
                self.robot_loop = {v.key: v.value for v in s.values}

    def on_com(self, rec: WalkRecord | None, walking: bool, msg: ComState, which: str) -> None:
        t = seconds_of(msg.header.stamp)
        if which == "com_est":
            # The cycle's F/T readings, as the estimator took them (one message, not two more topics
            # for this process to keep up with: it lost a quarter of its messages beside the robot).
            wrenches = {"left": wrench_array(msg.left_wrench), "right": wrench_array(msg.right_wrench)}
            self.wrenches_by_stamp[_ms(t)] = wrenches
        if rec is not None and walking:
            getattr(rec, which)[t] = list(array_of(msg.position))

    def on_zmp(self, rec: WalkRecord | None, walking: bool, msg: PointStamped) -> None:
        self.zmp_by_stamp[_ms(seconds_of(msg.header.stamp))] = [msg.point.x, msg.point.y]

    def on_pelvis(self, rec: WalkRecord | None, walking: bool, msg: Odometry) -> None:
        """Ground truth, for judging the walk only: has the robot fallen?"""
        q = msg.pose.pose.orientation
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q.x * q.x + q.y * q.y))))
        reason = fall_reason(msg.pose.pose.position.z, tilt, self.config)
        if rec is not None and reason and not rec.fell:
            rec.fell, rec.fall_reason = True, reason


def walk_errors(rec: WalkRecord) -> dict[str, float]:
    """The ZMP tracking error of ``irf-gait sim`` (``metrics.zmp_errors``: in the IRF, the measured
    ZMP placed on the planned footholds), and the same with the world ZMP as measured, which
    includes the robot's drift over the floor (``world_*``)."""
    if not rec.t or rec.path is None:
        nan = {"zmp_err_lateral_rms_m": math.nan, "zmp_err_forward_rms_m": math.nan}
        return {**nan, **{f"world_{k}": v for k, v in nan.items()}, "estimator_com_err_rms_m": math.nan}
    ref, hints = np.array(rec.zmp_ref_irf), np.array(rec.zmp_ref_irf)[:, 1]
    on_plan = zmp_errors(ref, to_irf_batch(rec.path, np.array(rec.zmp_on_plan), hints))
    world = zmp_errors(ref, to_irf_batch(rec.path, np.array(rec.zmp_meas), hints))
    common = sorted(set(rec.com_est) & set(rec.com_true))
    error = np.array([np.subtract(rec.com_est[t], rec.com_true[t]) for t in common]).reshape(-1, 3)
    estimator = float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) if common else math.nan
    return {**on_plan, **{f"world_{k}": v for k, v in world.items()}, "estimator_com_err_rms_m": estimator}


# The processes of each layout: the console scripts, the bridge first.
LAYOUTS = {
    "stack": ("irf_sim_bridge", "irf_robot_stack"),
    "three-processes": ("irf_sim_bridge", "irf_state_estimator", "irf_planner"),
}


def _node_arguments(name: str, mode: str) -> list[str]:
    """A process's ROS arguments in ``mode``: the bridge is told its mode; in lock-step the planner
    runs on the bridge's ``/clock``, in real time on the machine's, as the hardware's stamps are."""
    if name == "irf_sim_bridge":
        return ["--ros-args", "-p", f"mode:={mode}"] if mode != "lockstep" else []
    if name in ("irf_planner", "irf_robot_stack") and mode == "lockstep":
        return ["--ros-args", "-p", "use_sim_time:=true"]
    return []


def _start_nodes(logs: Path, layout: str, mode: str = "lockstep") -> dict[str, subprocess.Popen]:
    """The processes of ``layout`` in ``mode`` (the console scripts beside this Python)."""
    logs.mkdir(parents=True, exist_ok=True)
    procs = {}
    for name in LAYOUTS[layout]:
        args = _node_arguments(name, mode)
        with open(logs / f"{name}.log", "w") as log:
            beside = Path(sys.executable).parent / name  # the venv's; else the PATH's (a workspace)
            found = str(beside) if beside.exists() else shutil.which(name)
            if found is None:
                raise IrfGaitError(f"{name} is not installed beside {sys.executable} nor on the PATH")
            command = [found, *args]
            procs[name] = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
    return procs


def _stop_nodes(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT, as Ctrl-C in a terminal; killed if a node has not ended within 10 s."""
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs.values():
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# A turn_command not answered by a walk this long after it was sent was lost (planning a walk in
# the planner's thread takes 0.1-1.5 s on this machine, and its status says WALKING right after).
RESEND_S = 10.0


def run_demo(
    out: Path,
    timeout_per_walk_s: float = 240.0,
    bag: Path | None = None,
    layout: str = "stack",
    mode: str = "lockstep",
) -> dict[str, Any]:
    """The scripted walks on the processes of ``layout`` (``LAYOUTS``), the bridge in ``mode``
    (``config.BRIDGE_MODES``); with ``bag``, every topic is also recorded there (rosbag2, MCAP)."""
    if layout not in LAYOUTS:
        raise IrfGaitError(f"--layout takes {', '.join(LAYOUTS)}; got {layout!r}")
    if mode not in BRIDGE_MODES:
        raise IrfGaitError(f"--mode takes {', '.join(BRIDGE_MODES)}; got {mode!r}")
    out.mkdir(parents=True, exist_ok=True)
    context = Context()
    rclpy.init(context=context)
    executor = EventsExecutor(context=context)
    nodes: list[Node] = []
    procs: dict[str, subprocess.Popen] = {}
    started = time.perf_counter()
    try:
        recorder = BagRecorder(bag, context=context) if bag is not None else None
        nodes = [recorder] if recorder is not None else []  # destroyed (the bag closed) whatever comes
        script = DemoScript(context, load_config(), recorder)
        nodes.append(script.node)
        for node in nodes:
            executor.add_node(node)
        procs = _start_nodes(out / "logs", layout, mode)
        deadline = time.monotonic() + 90.0  # the robot's processes start on two cores
        while not script.robot_answered and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            for name, proc in procs.items():
                if proc.poll() is not None:
                    raise IrfGaitError(
                        f"{name} ended at its start (exit {proc.returncode}): see {out / 'logs'}"
                    )
        if not script.robot_answered:
            raise IrfGaitError(f"the robot did not answer in 90 s: see {out / 'logs'}")
        # The planner's process may see the robot before it has matched the script's publisher: a
        # turn_command sent before then is lost, and the walk never starts.
        while script.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        if script.pub.get_subscription_count() == 0:
            raise IrfGaitError(f"the planner did not subscribe to turn_command in 90 s: see {out / 'logs'}")
        for i, (name, command) in enumerate(SEQUENCE, 1):
            print(f"[demo] walk {i}/{len(SEQUENCE)}: {name} ({command.steps} steps)", flush=True)
            kappa = 0.0 if math.isinf(command.radius) else command.direction / command.radius
            script.records.append(WalkRecord(name, kappa=kappa))
            script.state = PlannerStatus.IDLE
            script.pub.publish(command)
            end = time.monotonic() + timeout_per_walk_s
            next_line, resend = time.monotonic() + 2.0, time.monotonic() + RESEND_S
            # The walk before's DONE, republished by the planner's periodic status until this walk is
            # taken, is not this walk's end (seen once in five runs: the demo moved on at once, and
            # sent the next walk while this one went on): only a DONE after this walk's WALKING is.
            while time.monotonic() < end and not (
                script.state == PlannerStatus.REJECTED
                or (script.state == PlannerStatus.DONE and script.current.accepted)
            ):
                executor.spin_once(timeout_sec=0.01)
                if script.state == PlannerStatus.FAULT:
                    break
                if (
                    not script.current.accepted
                    and script.state in (PlannerStatus.IDLE, PlannerStatus.DONE)
                    and time.monotonic() > resend
                ):
                    # Matched on the script's side only, the planner's reader may not have matched
                    # the script's writer yet, and a turn_command sent then is lost (seen once in
                    # two runs: the walk never started). Not walking well after: send it again.
                    resend += RESEND_S
                    script.pub.publish(command)
                if time.monotonic() >= next_line:
                    next_line += 2.0
                    print(
                        f"[demo]   step {script.steps_done}/{command.steps}, "
                        f"robot time {script.sim_time_s:.1f} s, "
                        f"realtime factor {script.realtime_factor:.2f}, COM height {script.com_z:.2f} m",
                        flush=True,
                    )
            rec = script.current
            script.replay(("ground_truth/pelvis",))  # has it fallen?
            print(f"[demo]   accepted: {rec.accepted}", flush=True)
            print(f"[demo]   {'FELL, ' if rec.fell else ''}status: {script.message}", flush=True)
        end = time.monotonic() + 1.5  # the planner's next /diagnostics, with the last walk in it
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        walked_s = time.perf_counter() - started
    finally:
        _stop_nodes(procs)
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    script.replay()
    summary = _summary(script, walked_s) | {"layout": layout, "mode": mode}
    _write(out, script, summary)
    return summary


def _summary(script: DemoScript, wall_s: float) -> dict[str, Any]:
    walks, cycle, loop = [], script.planner_cycle, script.robot_loop
    for rec in script.records:
        script.pair_readings(rec)
        walks.append(
            {
                "walk": rec.name,
                "steps_done": rec.steps_done,
                "fell": rec.fell,
                "setpoints": len(rec.t),
                # of them, those whose state's F/T readings came (the rest are left out of the RMS)
                "setpoints_with_readings": int(
                    np.isfinite(np.array(rec.zmp_on_plan, float).reshape(-1, 2)[:, 0]).sum()
                ),
                **walk_errors(rec),
                "fall_reason": rec.fall_reason,
                "accepted": rec.accepted,
                "status": rec.status,
            }
        )
    return {
        "walks": walks,
        "falls": sum(1 for w in walks if w["fell"]),
        "steps_total": sum(w["steps_done"] for w in walks),
        # the planner's /diagnostics: p50 / p99 over its last 2,000 cycles, the max over all
        "planner_cycle_ms": {
            "p50": _figure(cycle.get("compute p50 [ms]")),
            "p99": _figure(cycle.get("compute p99 [ms]")),
            "max": _figure(cycle.get("compute max, all [ms]")),
        },
        # the bridge's /diagnostics over the whole run: in real time, did the robot's loop and the
        # commands keep the 4 ms period (lock-step waits for every command: lag 0)
        "robot_loop": {
            "periods_within_0.5ms_percent": _figure(loop.get("period within 0.5 ms, all [%]")),
            "missed_deadlines": _figure(loop.get("missed deadlines")),
            "world_paused_s": _figure(loop.get("world paused [s]")),
            "command_lag_p50_ms": _figure(loop.get("command lag p50, all [ms]")),
            "command_lag_p99_ms": _figure(loop.get("command lag p99, all [ms]")),
            "command_lag_max_ms": _figure(loop.get("command lag max, all [ms]")),
        },
        "sim_time_s": script.sim_time_s,
        "realtime_factor": script.realtime_factor,
        "wall_s": wall_s,
    }


def _figure(text: str | None) -> float:
    try:
        return float(text) if text is not None else math.nan
    except ValueError:
        return math.nan


def _write(out: Path, script: DemoScript, summary: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=True))
    lines = ["# irf_gait_ros demo", "",
             "| walk | steps | fell | ZMP err RMS lateral / forward [cm] | world: lateral / forward [cm] "
             "| estimator COM err [mm] |",
             "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for w in summary["walks"]:
        lines.append(
            f"| {w['walk']} | {w['steps_done']} | {w['fell']} | {w['zmp_err_lateral_rms_m'] * 100:.2f} / "
            f"{w['zmp_err_forward_rms_m'] * 100:.2f} | {w['world_zmp_err_lateral_rms_m'] * 100:.2f} / "
            f"{w['world_zmp_err_forward_rms_m'] * 100:.2f} | {w['estimator_com_err_rms_m'] * 1000:.1f} |"
        )
    c, loop = summary["planner_cycle_ms"], summary["robot_loop"]
    lines += [
        "",
        f"Planner cycle: p50 {c['p50']:.2f} ms, p99 {c['p99']:.2f} ms, max {c['max']:.2f} ms; "
        f"robot time {summary['sim_time_s']:.1f} s in {summary['wall_s']:.1f} s wall "
        f"(realtime factor {summary['realtime_factor']:.2f}); falls: {summary['falls']}; "
        f"layout: {summary['layout']} (`--layout`), mode: {summary['mode']} (`--mode`).",
        f"The robot's loop (the bridge): {loop['periods_within_0.5ms_percent']:.2f} % of its periods within "
        f"0.5 ms of 4 ms, {loop['missed_deadlines']:.0f} deadlines missed, world paused "
        f"{loop['world_paused_s']:.2f} s; command lag p50 / p99 / max {loop['command_lag_p50_ms']:.0f} / "
        f"{loop['command_lag_p99_ms']:.0f} / {loop['command_lag_max_ms']:.0f} ms.",
        "",
        "ZMP errors: measured minus planned, in the IRF, as `irf-gait sim` takes them: the F/T ZMP",
        "(com_state's wrenches) placed on the planned footholds (gait_setpoint), over the setpoints whose",
        "state's readings came. The world columns take the world ZMP as measured (zmp_measured): they",
        "include the robot's drift over the floor, which adds up from walk to walk (its feet land a few",
        "mm short of the plan each step).",
    ]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    fig, (top, lat) = plt.subplots(1, 2, figsize=(14, 5.5), gridspec_kw={"width_ratios": [1.2, 1]})
    robot = script.config.robot
    for i, (rec, w) in enumerate(zip(script.records, summary["walks"], strict=True)):
        if not rec.t:
            continue
        colour = f"C{i}"
        for x, y_, yaw in rec.footprints.values():
            corners = foot_rectangle((x, y_), yaw, robot.foot_length_m, robot.foot_width_m)
            top.add_patch(Polygon(corners, closed=True, fill=False, ec=colour, lw=0.6, alpha=0.7))
        ref, meas = np.array(rec.zmp_ref), np.array(rec.zmp_meas)
        top.plot(ref[:, 0], ref[:, 1], "-", color=colour, lw=0.9, label=f"{i + 1}. {rec.name}: planned ZMP")
        top.plot(
            meas[:, 0], meas[:, 1], ".", color=colour, ms=1.2, alpha=0.5, label=f"{i + 1}. measured ZMP (F/T)"
        )
        t = np.array(rec.t) - script.first_stamp_s
        lateral = (np.array(rec.zmp_on_plan) - ref) if len(rec.zmp_on_plan) == len(ref) else meas - ref
        a = np.array(rec.alpha)
        rms = w["zmp_err_lateral_rms_m"] * 100
        lat.plot(
            t, (lateral[:, 0] * np.sin(a) - lateral[:, 1] * np.cos(a)) * 100, lw=0.7, color=colour,
            label=f"{i + 1}. {rec.name}: RMS {rms:.2f} cm",
        )  # fmt: skip
    top.add_patch(Polygon(np.zeros((3, 2)), fill=False, ec="0.4", lw=0.6, label="footprints (stance soles)"))
    top.set_aspect("equal")
    top.set_xlabel("world x [m]")
    top.set_ylabel("world y [m]")
    top.set_title("the three walks: footprints, planned and measured ZMP")
    top.legend(fontsize=7, loc="best")
    lat.set_xlabel("robot time since its first state [s]")
    lat.set_ylabel("measured - planned ZMP, lateral [cm]")
    lat.set_title("lateral ZMP error (the F/T ZMP on the planned footholds)")
    lat.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "demo.png", dpi=100)
    plt.close(fig)

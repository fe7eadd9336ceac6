"""`make demo` / `irf-gait demo`: the three nodes in one process, a scripted walk sent over topics.

The sequence (a right turn at 2 km/h on r_c = 0.67 m, a straight walk, a left turn at 1 km/h on
r_c = 1.06 m) is published as TurnCommands by a script node that waits for each walk's DONE; the
PyBullet bridge (the hardware), the state estimator and the planner run in lock-step on sim time.
Each walk starts where the estimator puts the robot (re-anchoring). At the end: plots, summary.md and
summary.json under the output folder.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped, WrenchStamped
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from irf_gait_ros.config import Config, load_config
from irf_gait_ros.control.on_plan import zmp_on_plan
from irf_gait_ros.planning.irf_frame import ReferencePath
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.ros.common import LATCHED, RELIABLE, array_of, seconds_of, wrench_array, yaw_of
from irf_gait_ros.ros.planner_node import PlannerNode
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
    accepted: str = ""  # the planner's status when it accepted the walk
    com_est: dict[float, list[float]] = field(default_factory=dict)  # stamp -> the estimator's COM
    com_true: dict[float, list[float]] = field(default_factory=dict)  # stamp -> the simulator's
    com: list[list[float]] = field(default_factory=list)
    steps_done: int = 0
    fell: bool = False
    fall_reason: str = ""
    status: str = ""
    path: ReferencePath | None = None  # the walk's reference path (its IRF), taken at its end


class DemoScript:
    """The user: publishes the sequence and records what comes back."""

    def __init__(self, context: Context, config: Config) -> None:
        self.config = config
        self.node = Node("demo_script", context=context)
        self.pub = self.node.create_publisher(TurnCommand, "turn_command", RELIABLE)
        self.node.create_subscription(PlannerStatus, "planner_status", self.on_status, LATCHED)
        self.node.create_subscription(GaitSetpoint, "gait_setpoint", self.on_setpoint, RELIABLE)
        self.node.create_subscription(PointStamped, "zmp_measured", self.on_zmp, RELIABLE)
        self.node.create_subscription(Odometry, "ground_truth/pelvis", self.on_pelvis, RELIABLE)
        self.node.create_subscription(ComState, "com_state", lambda m: self.on_com(m, "com_est"), RELIABLE)
        self.node.create_subscription(
            ComState, "ground_truth/com_state", lambda m: self.on_com(m, "com_true"), RELIABLE
        )
        for side in SIDES:
            self.node.create_subscription(
                WrenchStamped, f"foot_wrench/{side}", lambda m, s=side: self.on_wrench(s, m), RELIABLE
            )
        self.records: list[WalkRecord] = []
        self.state, self.message, self.steps_done = PlannerStatus.IDLE, "", 0
        self.last_zmp: list[float] | None = None
        self.wrenches = {side: np.zeros(6) for side in SIDES}  # in each sole's frame
        self.com_z = 1.0

    @property
    def current(self) -> WalkRecord | None:
        return self.records[-1] if self.records else None

    def on_status(self, msg: PlannerStatus) -> None:
        self.state, self.message, self.steps_done = msg.state, msg.message, msg.steps_done
        if self.current is not None:
            self.current.steps_done, self.current.status = msg.steps_done, msg.message
            if msg.state == PlannerStatus.WALKING and not self.current.accepted:
                self.current.accepted = msg.message.split(" | ")[0]

    def on_setpoint(self, msg: GaitSetpoint) -> None:
        rec = self.current
        if rec is None or self.state != PlannerStatus.WALKING:
            return  # before this walk was accepted: a late setpoint of the walk before
        rec.t.append(seconds_of(msg.header.stamp))
        rec.zmp_ref.append([msg.zmp.x, msg.zmp.y])
        rec.zmp_ref_irf.append([msg.zmp_irf.x, msg.zmp_irf.y])
        rec.alpha.append(msg.alpha)
        rec.zmp_meas.append(self.last_zmp if self.last_zmp is not None else [math.nan, math.nan])
        soles = {
            "left": (array_of(msg.left_foot.position), yaw_of(msg.left_foot.orientation)),
            "right": (array_of(msg.right_foot.position), yaw_of(msg.right_foot.orientation)),
        }
        placed = zmp_on_plan(self.wrenches, soles)
        rec.zmp_on_plan.append(list(placed) if placed is not None else [math.nan, math.nan])
        rec.com.append([msg.com.x, msg.com.y])

    def on_com(self, msg: ComState, which: str) -> None:
        if self.current is not None and self.state == PlannerStatus.WALKING:
            getattr(self.current, which)[seconds_of(msg.header.stamp)] = list(array_of(msg.position))

    def on_zmp(self, msg: PointStamped) -> None:
        self.last_zmp = [msg.point.x, msg.point.y]

    def on_wrench(self, side: str, msg: WrenchStamped) -> None:
        self.wrenches[side] = wrench_array(msg.wrench)

    def on_pelvis(self, msg: Odometry) -> None:
        """Ground truth, for judging the walk only: has the robot fallen?"""
        q = msg.pose.pose.orientation
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q.x * q.x + q.y * q.y))))
        self.com_z = msg.pose.pose.position.z
        reason = fall_reason(self.com_z, tilt, self.config)
        if self.current is not None and reason and not self.current.fell:
            self.current.fell, self.current.fall_reason = True, reason


def walk_errors(rec: WalkRecord) -> dict[str, float]:
    """The ZMP tracking error of ``irf-gait sim`` (``metrics.zmp_errors``: in the IRF, the measured
    ZMP placed on the planned footholds), and the same with the world ZMP as measured, which
    includes the robot's drift over the floor (``world_*``)."""
    if not rec.t or rec.path is None:
        nan = {"zmp_err_lateral_rms_m": math.nan, "zmp_err_forward_rms_m": math.nan}
        return {**nan, **{f"world_{k}": v for k, v in nan.items()}}
    ref, hints = np.array(rec.zmp_ref_irf), np.array(rec.zmp_ref_irf)[:, 1]
    on_plan = zmp_errors(ref, to_irf_batch(rec.path, np.array(rec.zmp_on_plan), hints))
    world = zmp_errors(ref, to_irf_batch(rec.path, np.array(rec.zmp_meas), hints))
    common = sorted(set(rec.com_est) & set(rec.com_true))
    error = np.array([np.subtract(rec.com_est[t], rec.com_true[t]) for t in common]).reshape(-1, 3)
    estimator = float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) if common else math.nan
    return {**on_plan, **{f"world_{k}": v for k, v in world.items()}, "estimator_com_err_rms_m": estimator}


def run_demo(out: Path, timeout_per_walk_s: float = 240.0, bag: Path | None = None) -> dict[str, Any]:
    """The scripted walks; with ``bag``, every topic is also recorded there (rosbag2, MCAP)."""
    from irf_gait_ros.ros.estimator_node import EstimatorNode
    from sim_bridge.bridge_node import BridgeNode

    out.mkdir(parents=True, exist_ok=True)
    for name in (
        "irf_planner",
        "irf_sim_bridge",
        "irf_state_estimator",
    ):  # the demo prints its own progress lines
        rclpy.logging.set_logger_level(name, rclpy.logging.LoggingSeverity.WARN)
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes: list[Node] = []
    started = time.perf_counter()
    try:
        bridge = BridgeNode(context=context)
        estimator = EstimatorNode(context=context)
        planner = PlannerNode(
            context=context, parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]
        )
        script = DemoScript(context, load_config())
        nodes = [bridge, estimator, planner, script.node]
        if bag is not None:
            from irf_gait_ros.ros.recorder import BagRecorder

            nodes.append(BagRecorder(bag, context=context))
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while script.last_zmp is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        for i, (name, command) in enumerate(SEQUENCE, 1):
            print(f"[demo] walk {i}/{len(SEQUENCE)}: {name} ({command.steps} steps)", flush=True)
            script.records.append(WalkRecord(name))
            script.state = PlannerStatus.IDLE
            script.pub.publish(command)
            end = time.monotonic() + timeout_per_walk_s
            next_line = time.monotonic() + 2.0
            while time.monotonic() < end and script.state not in (PlannerStatus.DONE, PlannerStatus.REJECTED):
                executor.spin_once(timeout_sec=0.01)
                if script.state == PlannerStatus.FAULT:
                    break
                if time.monotonic() >= next_line:
                    next_line += 2.0
                    print(
                        f"[demo]   step {script.steps_done}/{command.steps}, sim t {bridge.robot.t:.1f} s, "
                        f"realtime factor {bridge.realtime_factor:.2f}, COM height {script.com_z:.2f} m",
                        flush=True,
                    )
            rec = script.current
            if planner.session.planner is not None:
                rec.path = planner.session.planner.footsteps.path
            print(f"[demo]   accepted: {rec.accepted}", flush=True)
            print(f"[demo]   {'FELL, ' if rec.fell else ''}status: {script.message}", flush=True)
        cycle_ms = np.array(planner.compute.values) * 1e3
        summary = _summary(script, bridge, cycle_ms, time.perf_counter() - started)
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    _write(out, script, summary)
    return summary


def _summary(script: DemoScript, bridge, cycle_ms: np.ndarray, wall_s: float) -> dict[str, Any]:
    walks = []
    for rec in script.records:
        walks.append(
            {
                "walk": rec.name,
                "steps_done": rec.steps_done,
                "fell": rec.fell,
                "setpoints": len(rec.t),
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
        "planner_cycle_ms": {
            "p50": float(np.percentile(cycle_ms, 50)) if cycle_ms.size else math.nan,
            "p99": float(np.percentile(cycle_ms, 99)) if cycle_ms.size else math.nan,
            "max": float(cycle_ms.max()) if cycle_ms.size else math.nan,
        },
        "sim_time_s": bridge.robot.t,
        "realtime_factor": bridge.realtime_factor,
        "wall_s": wall_s,
    }


def _write(out: Path, script: DemoScript, summary: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    c = summary["planner_cycle_ms"]
    lines += [
        "",
        f"Planner cycle: p50 {c['p50']:.2f} ms, p99 {c['p99']:.2f} ms, max {c['max']:.2f} ms; "
        f"sim time {summary['sim_time_s']:.1f} s in {summary['wall_s']:.1f} s wall "
        f"(realtime factor {summary['realtime_factor']:.2f}); falls: {summary['falls']}.",
        "",
        "ZMP errors: measured minus planned, in the IRF, as `irf-gait sim` takes them: the F/T ZMP",
        "(foot_wrench/*) placed on the planned footholds (gait_setpoint). The world columns take the",
        "world ZMP as measured (zmp_measured): they include the robot's drift over the floor, which adds",
        "up from walk to walk (its feet land a few mm short of the plan each step).",
    ]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    fig, (top, lat) = plt.subplots(1, 2, figsize=(13, 5))
    for rec in script.records:
        if not rec.t:
            continue
        ref, meas, com = np.array(rec.zmp_ref), np.array(rec.zmp_meas), np.array(rec.com)
        top.plot(ref[:, 0], ref[:, 1], lw=0.8, label=f"{rec.name}: planned ZMP")
        top.plot(com[:, 0], com[:, 1], lw=1.2, label=f"{rec.name}: planned COM")
        top.plot(meas[:, 0], meas[:, 1], ".", ms=1)
        t = np.array(rec.t)
        a = np.array(rec.alpha)
        err = meas - ref
        lat.plot(t, (err[:, 0] * np.sin(a) - err[:, 1] * np.cos(a)) * 100, lw=0.7, label=rec.name)
    top.set_aspect("equal")
    top.set_title("top view (dots: measured ZMP)")
    top.legend(fontsize=7)
    lat.set_xlabel("sim t [s]")
    lat.set_ylabel("measured - planned ZMP, lateral [cm]")
    lat.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "demo.png", dpi=100)
    plt.close(fig)

"""The three nodes as a user starts them, with no arguments (the bridge's ``mode`` aside): the rhythm,
the walk action, ``/diagnostics`` and a Ctrl-C while walking.

    .venv/bin/python scripts/ros_timing.py [--mode lockstep|realtime] [--walk-s 60] [--load N] [--stack]
        [--freeze-ms 100 --freezes 3] [--preview on|off] [--until-done]

It sends a ``walk`` goal long enough to walk ``--walk-s`` seconds of the robot's time, records the
``gait_setpoint`` stamps (their gaps: within 0.5 ms of 4 ms, p50/p99/max) and the action's feedback,
reads the nodes' ``/diagnostics``, then sends SIGINT to all three while the robot walks and checks
that each exits 0 with no traceback. ``--load N`` runs N busy processes meanwhile (a loaded machine).
``--freezes K --freeze-ms D`` stops the planner's process (SIGSTOP) K times for D ms at random moments
of the walk (``--seed``) and continues it (SIGCONT): a frozen controller. ``--preview off`` starts
the planner without the command preview (``control.preview_horizon_s:=0``). ``--until-done`` waits
for the walk's result (DONE) after the measured time. The processes' resident memory is sampled
every 5 s. The last line, ``RESULT {...}``, is the run's figures as JSON.
Checks: the robot does not fall; lock-step: >= 99 % of the setpoint gaps within 0.5 ms of 4 ms;
real time: >= 99 % of the bridge loop's periods within 0.5 ms of 4 ms unless loaded (the planner's
gaps and the commands' lag are printed). Prints one line per figure; exit 1 when a check fails.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from irf_gait_msgs.action import Walk
from irf_gait_msgs.msg import GaitSetpoint, PlannerStatus
from rclpy.action import ActionClient
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from irf_gait_ros.config import BRIDGE_MODES, ENGINES
from irf_gait_ros.ros.common import RELIABLE, destroy_action_endpoints, seconds_of
from irf_gait_ros.ros.diagnostics import histogram_percentile

BIN = Path(sys.executable).parent
PERIOD_S, TOLERANCE_S = 0.004, 0.0005


class Probe(Node):
    def __init__(self) -> None:
        super().__init__("timing_probe")
        self.stamps: list[float] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.feedback: list[Walk.Feedback] = []
        self.create_subscription(GaitSetpoint, "gait_setpoint", self.on_setpoint, RELIABLE)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, RELIABLE)
        # The simulator's truth, from the bridge's /diagnostics (a 250 Hz ground-truth topic would
        # cost the bridge and this probe CPU the nodes under test need): did the robot stay up?
        self.com_z_min = float("inf")
        self.fell_at: float | None = None  # s into the walk of the first COM below the fall height
        self.states: list[tuple[int, str]] = []
        self.create_subscription(PlannerStatus, "planner_status", self.on_status, RELIABLE)
        self.walk = ActionClient(self, Walk, "walk")
        self.spinner: EventsExecutor | None = None

    def destroy_node(self) -> None:
        destroy_action_endpoints(self)  # its walk client
        super().destroy_node()

    def on_setpoint(self, msg: GaitSetpoint) -> None:
        self.stamps.append(seconds_of(msg.header.stamp))

    def on_status(self, msg: PlannerStatus) -> None:
        if not self.states or self.states[-1][0] != msg.state:
            self.states.append((msg.state, msg.message))

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.diagnostics[s.name] = {kv.key: kv.value for kv in s.values}
            if s.name == "irf_sim_bridge: hardware loop" and self.stamps:
                values = self.diagnostics[s.name]
                self.com_z_min = float(values.get("lowest COM height (truth) [m]", "inf"))
                fell = float(values.get("fell at (stamp) [s]", "nan"))
                if fell == fell and self.fell_at is None:
                    self.fell_at = fell - self.stamps[0]

    def spin_until(self, done, timeout_s: float) -> bool:
        # One executor for the whole run, the nodes' own kind: rclpy.spin_once(node) builds one
        # per call, which made this probe a quarter of a core on a machine with none to spare.
        if self.spinner is None:
            self.spinner = EventsExecutor()
            self.spinner.add_node(self)
        end = time.monotonic() + timeout_s
        while not done() and time.monotonic() < end:
            self.spinner.spin_once(timeout_sec=0.01)
        return bool(done())


def resident_kb(pid: int) -> int:
    """A process's resident memory (VmRSS, kB); 0 once it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def cpu_s(pid: int) -> float:
    """A process's CPU time so far (user + system, s); nan once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def lag_histogram(text: str | None) -> dict[int, int]:
    """The bridge's ``command lag histogram [periods:count]`` as {periods: count}."""
    return {int(k): int(v) for k, v in (pair.split(":") for pair in (text or "").split())}


def lag_figures(before: dict[int, int], after: dict[int, int]) -> dict[str, float]:
    """The commands' lag (ms) p50/p99/max over the steps between two histograms: the walk alone,
    without the standstill before it (where the walk's planning holds the standing command)."""
    counts = {k: after[k] - before.get(k, 0) for k in after if after[k] > before.get(k, 0)}
    if not counts:
        return {}
    period_ms = PERIOD_S * 1e3
    return {
        "p50_ms": histogram_percentile(counts, 0.5) * period_ms,
        "p99_ms": histogram_percentile(counts, 0.99) * period_ms,
        "max_ms": max(counts) * period_ms,
    }


def gap_figures(stamps: list[float]) -> dict[str, float]:
    gaps = np.diff(np.asarray(stamps))
    if gaps.size == 0:
        return {"gaps": 0}
    ms = gaps * 1e3
    return {
        "gaps": int(gaps.size),
        "within_0.5ms": float(np.mean(np.abs(gaps - PERIOD_S) <= TOLERANCE_S + 1e-9)),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "max_at_s": float(stamps[int(np.argmax(gaps)) + 1] - stamps[0]),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", choices=BRIDGE_MODES, default="lockstep")
    parser.add_argument("--engine", choices=ENGINES, default="pybullet", help="the bridge's")
    parser.add_argument("--walk-s", type=float, default=60.0, help="robot time walked while measured [s]")
    parser.add_argument("--load", type=int, default=0, help="busy processes meanwhile")
    parser.add_argument(
        "--stack", action="store_true", help="estimator and planner in one process (irf_robot_stack)"
    )
    parser.add_argument("--freezes", type=int, default=0, help="times the planner is stopped (SIGSTOP)")
    parser.add_argument("--freeze-ms", type=float, default=100.0, help="how long each freeze lasts [ms]")
    parser.add_argument("--seed", type=int, default=0, help="of the freezes' moments")
    parser.add_argument("--preview", choices=("on", "off"), default="on", help="the command preview")
    parser.add_argument(
        "--rt-priority", type=int, help="SCHED_FIFO priority of the robot stack's nodes (default: theirs)"
    )
    parser.add_argument("--until-done", action="store_true", help="wait for the walk's result")
    parser.add_argument("--profile", type=Path, help="run the robot's processes under cProfile, into here")
    args = parser.parse_args()
    logs = Path(tempfile.mkdtemp(prefix="irf_timing_"))
    bridge_args = ["--ros-args", "-p", f"mode:={args.mode}", "-p", f"engine:={args.engine}"]
    procs = {}
    priority = ["-p", f"rt_priority:={args.rt_priority}"] if args.rt_priority is not None else []
    preview = [] if args.preview == "on" else ["-p", "control.preview_horizon_s:=0.0"]
    planner_args = ["--ros-args", *preview, *priority] if preview or priority else []
    estimator_args = ["--ros-args", *priority] if priority else []
    robot = (
        [("irf_robot_stack", planner_args)]
        if args.stack
        else [("irf_state_estimator", estimator_args), ("irf_planner", planner_args)]
    )
    for name, extra in (("irf_sim_bridge", bridge_args), *robot):
        err = open(logs / f"{name}.err", "w")  # noqa: SIM115 (closed with the process)
        command = [str(BIN / name), *extra]
        if args.profile is not None:
            args.profile.mkdir(parents=True, exist_ok=True)
            command = [sys.executable, "-m", "cProfile", "-o", str(args.profile / f"{name}.prof"), *command]
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=err)
        procs[name] = (proc, err)
    load: list[subprocess.Popen] = []
    rclpy.init()
    probe = Probe()
    ok = True
    frozen = procs["irf_robot_stack" if args.stack else "irf_planner"][0]
    rng = np.random.default_rng(args.seed)
    # The freezes' moments (s of the walk): random, 5 s in at the earliest and 3 s apart at least.
    moments: list[float] = []
    while len(moments) < args.freezes:
        t = float(rng.uniform(5.0, max(args.walk_s - 3.0, 6.0)))
        if all(abs(t - m) >= 3.0 for m in moments):
            moments.append(t)
    moments.sort()
    freezes_done: list[float] = []
    memory: dict[str, list[tuple[float, int]]] = {name: [] for name in procs}
    result: dict[str, object] = {"mode": args.mode, "stack": args.stack, "load": args.load}
    try:
        assert probe.walk.wait_for_server(timeout_sec=60.0), "no walk action server"
        steps = int(np.ceil(args.walk_s / 0.6)) + 4
        goal = Walk.Goal(steps=steps, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1)
        sent = probe.walk.send_goal_async(goal, feedback_callback=lambda f: probe.feedback.append(f.feedback))
        assert probe.spin_until(sent.done, 60.0), "the goal got no answer"
        handle = sent.result()
        print(f"walk goal of {steps} steps accepted: {handle.accepted}")
        ok &= handle.accepted
        # Busy processes, each a fresh interpreter: a fork of this one would inherit rclpy's signal
        # handlers and outlive a terminate().
        busy = [sys.executable, "-c", "while True: pass"]
        load += [subprocess.Popen(busy) for _ in range(args.load)]
        first = probe.spin_until(lambda: probe.stamps, 60.0)
        probe.diagnostics.clear()  # the bridge's lag so far: the standstill and the walk's planning
        probe.spin_until(lambda: "irf_sim_bridge: hardware loop" in probe.diagnostics, 3.0)
        lag_before = lag_histogram(
            probe.diagnostics.get("irf_sim_bridge: hardware loop", {}).get(
                "command lag histogram [periods:count]"
            )
        )
        t0 = time.monotonic()
        cpu0 = {name: cpu_s(proc.pid) for name, (proc, _) in procs.items()} | {"probe": time.process_time()}
        next_sample = t0

        def walked() -> float:
            return probe.stamps[-1] - probe.stamps[0]

        def measured() -> bool:
            nonlocal next_sample
            if moments and walked() >= moments[0]:
                at = moments.pop(0)
                frozen.send_signal(signal.SIGSTOP)
                time.sleep(args.freeze_ms / 1e3)
                frozen.send_signal(signal.SIGCONT)
                freezes_done.append(at)
            if time.monotonic() >= next_sample:
                next_sample += 5.0
                for name, (proc, _) in procs.items():
                    memory[name].append((time.monotonic() - t0, resident_kb(proc.pid)))
            # A fall ends the measurement (the bridge's report of it holds the figures): the
            # setpoints whose stamps count the walk stop with it, and the probe waited 3x the walk.
            return walked() >= args.walk_s or probe.fell_at is not None

        probe.spin_until(measured, 3 * args.walk_s + 60)
        wall = time.monotonic() - t0
        cpu1 = {name: cpu_s(proc.pid) for name, (proc, _) in procs.items()} | {"probe": time.process_time()}
        shares = {name: round(100 * (cpu1[name] - cpu0[name]) / wall, 1) for name in cpu0}
        print(f"CPU over the walk [% of one core]: {shares}")
        result["cpu_percent"] = shares
        figures = gap_figures(probe.stamps)
        print(
            f"mode {args.mode}, load {args.load}: {figures} over "
            f"{probe.stamps[-1] - probe.stamps[0]:.1f} s of the robot's time in {wall:.1f} s wall; "
            f"feedback messages {len(probe.feedback)} "
            f"(steps done {probe.feedback[-1].steps_done if probe.feedback else 0})"
        )
        fell = "no fall" if probe.fell_at is None else f"FELL {probe.fell_at:.1f} s into the walk"
        print(f"lowest COM (ground truth) {probe.com_z_min:.3f} m, {fell}; planner states {probe.states}")
        # The rhythm: in lock-step every planner cycle is 4 ms of the bridge's time; in real time the
        # hardware loop's own periods (below) must hold on a quiet machine, while the planner may
        # skip a state (its gaps are reported) and catches its plan up by the stamps.
        rhythm = figures.get("within_0.5ms", 0.0) >= 0.99 if args.mode == "lockstep" else True
        ok &= bool(first) and rhythm and probe.com_z_min > 0.6
        ok &= len(probe.feedback) >= probe.feedback[-1].steps_done if probe.feedback else False
        probe.diagnostics.clear()
        probe.spin_until(lambda: len(probe.diagnostics) >= 5, 5.0)
        for name, values in sorted(probe.diagnostics.items()):
            print(f"diagnostics {name}: {values}")
        ok &= len(probe.diagnostics) >= 5
        if args.until_done:
            outcome = handle.get_result_async()
            probe.spin_until(outcome.done, 120.0)
            answer = outcome.result().result if outcome.done() else None
            walk_status = "no result" if answer is None else "done" if answer.success else answer.message
            print(f"walk result: {walk_status} ({answer.steps_done if answer else 0} steps); freezes at "
                  f"{freezes_done} s of the walk")  # fmt: skip
            result["walk_result"] = walk_status
            ok &= walk_status == "done"
        result |= {
            "walked_s": round(walked(), 2), "fell_at_s": probe.fell_at, "freezes_at_s": freezes_done,
            "freeze_ms": args.freeze_ms, "preview": args.preview, "setpoint_gaps": figures,
        }  # fmt: skip
        for name, samples in memory.items():
            rss = [kb for _, kb in samples]
            if rss:
                warm = rss[min(len(rss) - 1, 12)]  # after a minute
                print(f"resident memory {name}: {rss[0]} kB at start, {warm} kB after 1 min, "
                      f"{rss[-1]} kB at end")  # fmt: skip
                result[f"rss_kb {name}"] = {"start": rss[0], "warm": warm, "end": rss[-1], "max": max(rss),
                                            "every_min": rss[::12]}  # fmt: skip
        if args.mode == "realtime":  # the loop's real rhythm (wall clock), over the whole run
            loop = probe.diagnostics.get("irf_sim_bridge: hardware loop", {})
            on_time = float(loop.get("period within 0.5 ms, all [%]", "nan"))
            print(
                f"real-time loop: {on_time:.2f} % of {loop.get('period count, all')} periods within 0.5 ms "
                f"of 4 ms; p50/p99/max {loop.get('period p50 [ms]')}/{loop.get('period p99 [ms]')}/"
                f"{loop.get('period max [ms]')} ms (last 10 s); "
                f"missed deadlines {loop.get('missed deadlines')}; command lag p50/p99/max "
                f"{loop.get('command lag p50 [ms]')}/{loop.get('command lag p99 [ms]')}/"
                f"{loop.get('command lag max [ms]')} ms"
            )
            cycle = probe.diagnostics.get("irf_planner: control cycle", {})
            print(
                f"planner: compute p50/p99/max {cycle.get('compute p50 [ms]')}/"
                f"{cycle.get('compute p99 [ms]')}/{cycle.get('compute max [ms]')} ms; state to command "
                f"p50/p99/max {cycle.get('state to command p50 [ms]')}/"
                f"{cycle.get('state to command p99 [ms]')}/"
                f"{cycle.get('state to command max [ms]')} ms; state periods "
                f"within 0.5 ms {cycle.get('state periods within 0.5 ms [%]')} % (last 10 s)"
            )
            ok &= on_time >= 99.0 or args.load > 0  # under load: reported, not required
            keys = ("compute p50 [ms]", "compute p99 [ms]", "compute max, all [ms]",
                    "state to command p50 [ms]", "state to command p99 [ms]",
                    "missed deadlines (compute > period)", "state period within 0.5 ms, all [%]")  # fmt: skip
            result |= {f"planner {k}": cycle.get(k) for k in keys}
            keys = ("period within 0.5 ms, all [%]", "missed deadlines", "command lag p50, all [ms]",
                    "command lag p99, all [ms]", "command lag max, all [ms]",
                    "periods played from a preview", "longest preview run [periods]")  # fmt: skip
            result |= {f"bridge {k}": loop.get(k) for k in keys}
            walk_lag = lag_figures(
                lag_before, lag_histogram(loop.get("command lag histogram [periods:count]"))
            )
            print(f"command lag over the walk: {walk_lag}")
            result["walk command lag"] = walk_lag
    finally:
        for proc in load:
            proc.kill()
            proc.wait()
        probe.destroy_node()
        rclpy.try_shutdown()
        for proc, _ in procs.values():  # Ctrl-C while the robot walks
            proc.send_signal(signal.SIGINT)
        for name, (proc, err) in procs.items():
            try:
                code = proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = "killed after 10 s"
            err.close()
            text = (logs / f"{name}.err").read_text()
            traceback = "Traceback" in text
            print(f"SIGINT while walking: {name} exit {code}, traceback {traceback}")
            ok &= code == 0 and not traceback
    print("ALL CHECKS PASSED" if ok else "SOME CHECKS FAILED", f"(logs in {logs})")
    result["ok"] = bool(ok)
    print("RESULT " + json.dumps(result))
    return 0 if ok else 1


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sys.exit(main())

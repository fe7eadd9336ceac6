"""Launch-free ROS 2 test plumbing, as in rclpy's own tests: own Context, one executor, deadlines."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from irf_gait_ros.ros.common import RELIABLE, destroy_action_endpoints


@contextmanager
def ros_context() -> Iterator[tuple[Context, Executor]]:
    """A private rclpy Context with rclpy's EventsExecutor bound to it (the nodes' own, ``node_main``);
    torn down on exit, the nodes still on the executor destroyed first (``destroy_nodes``). The
    SingleThreadedExecutor rebuilds its wait set at every spin: a probe beside real-time processes
    took 12-33 % of a core with it for two 250 Hz topics, and the nodes in one process with it
    walked at a third of the speed (the cmd_vel test: 116 s, 43 s with this one)."""
    context = Context()
    rclpy.init(context=context)
    executor = EventsExecutor(context=context)
    try:
        yield context, executor
    finally:
        destroy_nodes(executor)
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def destroy_nodes(executor: Executor, nodes: tuple[Node, ...] | None = None) -> None:
    """``nodes`` (default: all of the executor's) taken off ``executor`` and destroyed, their action
    clients and servers first (``destroy_action_endpoints``: a test's own are not left to the
    garbage collector)."""
    for node in list(executor.get_nodes()) if nodes is None else nodes:
        executor.remove_node(node)
        destroy_action_endpoints(node)
        node.destroy_node()


def spin_until(executor: Executor, done: Callable[[], bool], timeout_s: float) -> bool:
    """spin_once in a loop until done() holds or the wall-clock deadline passes; returns done()."""
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return done()


BIN = Path(sys.executable).parent


def start_nodes(names: tuple[str, ...], log_dir: Path, mode: str = "lockstep") -> tuple[list, dict]:
    """The console scripts ``names`` as processes, as a user starts them (no arguments; the bridge
    in real time given ``mode`` "realtime"), each writing to ``<log_dir>/<name>.log``: the
    processes and their logs by name."""
    logs = {name: log_dir / f"{name}.log" for name in names}
    extra = {"irf_sim_bridge": ["--ros-args", "-p", "mode:=realtime"]} if mode == "realtime" else {}
    procs = [
        subprocess.Popen(
            [str(BIN / n), *extra.get(n, [])],
            stdout=logs[n].open("w"),
            stderr=subprocess.STDOUT,
            env=os.environ,
        )
        for n in names
    ]
    return procs, logs


def interrupt(procs: list[subprocess.Popen], logs: dict[str, Path]) -> dict[str, int]:
    """SIGINT every process (a user's Ctrl-C), then each one's exit code. One still running past
    15 s has its native stacks taken (py-spy) and is asked for its Python ones (SIGUSR1,
    ``node_main``: into its log), is killed, and is named in the failure with both and the end of
    its log."""
    for proc in procs:
        proc.send_signal(signal.SIGINT)
    codes, hung = {}, []
    for name, proc in zip(logs, procs, strict=True):
        try:
            codes[name] = proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            native = _native_stacks(proc.pid)
            proc.send_signal(signal.SIGUSR1)
            time.sleep(2.0)
            proc.kill()
            proc.wait()
            tail = logs[name].read_text()[-6000:]
            hung.append(f"{name} still running 15 s after SIGINT; its log ends:\n{tail}\n{native}")
    assert not hung, "\n".join(hung)
    return codes


def _native_stacks(pid: int) -> str:
    """Every thread's stack of process ``pid``, the C/C++ frames included (py-spy), or why not: where
    a process hangs inside the middleware, its Python stack stops at the call into it."""
    spy = BIN / "py-spy"
    if not spy.exists():
        return "(no py-spy for the native stacks)"
    try:
        done = subprocess.run(
            [str(spy), "dump", "--native", "--pid", str(pid)], capture_output=True, text=True, timeout=30
        )
    except subprocess.TimeoutExpired:
        return "(py-spy dump timed out)"
    return f"native stacks (py-spy):\n{(done.stdout + done.stderr)[-12000:]}"


def assert_clean_exits(codes: dict[str, int], logs: dict[str, Path]) -> None:
    """Every process exited 0 and its log has no traceback."""
    for name, code in codes.items():
        text = logs[name].read_text()
        assert code == 0 and "Traceback" not in text, (name, code, text[-2000:])


class BridgeTruth:
    """The simulator's truth from the bridge's ``/diagnostics`` (1 Hz): the lowest COM height so
    far and its refused commands. A probe of a real-time walk reads these rather than the 250 Hz
    ground-truth topic, whose traffic costs the processes under test the CPU they need."""

    LOOP = "irf_sim_bridge: hardware loop"

    def __init__(self, node: Node) -> None:
        self.values: dict[str, str] = {}
        self.reports: list[dict[str, str]] = []  # every report, oldest first (1 Hz: small)
        self.received = 0
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, RELIABLE)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == self.LOOP:
                self.values = {kv.key: kv.value for kv in status.values}
                self.reports.append(self.values)
                self.received += 1

    @property
    def lowest_com_m(self) -> float:
        return float(self.values.get("lowest COM height (truth) [m]", "nan"))

    def timing(self) -> str:
        """The loop's real-time figures, for a failure's message: what the robot went through."""
        keys = (
            "periods within 0.5 ms [%]",
            "missed deadlines",
            "world paused [s]",
            "command lag p99, all [ms]",
            "command lag max, all [ms]",
            "periods played from a preview",
            "longest preview run [periods]",
            "fell at (stamp) [s]",
        )
        return "; ".join(f"{k} {self.values.get(k, '?')}" for k in keys)

    @property
    def refused_commands(self) -> int:
        return int(self.values.get("refused joint_commands", "0"))

    def refresh(self, executor: Executor, timeout_s: float = 5.0) -> bool:
        """Wait for the bridge's next report (after what the caller waited for)."""
        seen = self.received
        return spin_until(executor, lambda: self.received > seen, timeout_s)

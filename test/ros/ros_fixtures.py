"""Launch-free ROS 2 test plumbing, as in rclpy's own tests: own Context, one executor, deadlines."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor


@contextmanager
def ros_context() -> Iterator[tuple[Context, SingleThreadedExecutor]]:
    """A private rclpy Context with a SingleThreadedExecutor bound to it; torn down on exit."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        yield context, executor
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def spin_until(executor: SingleThreadedExecutor, done: Callable[[], bool], timeout_s: float) -> bool:
    """spin_once in a loop until done() holds or the wall-clock deadline passes; returns done()."""
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return done()


def interrupt(procs: list[subprocess.Popen], names: list[str]) -> dict[str, int]:
    """SIGINT every process (a user's Ctrl-C), then each one's exit code (killed past 15 s)."""
    for proc in procs:
        proc.send_signal(signal.SIGINT)
    codes = {}
    for name, proc in zip(names, procs, strict=True):
        try:
            codes[name] = proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    return codes


def assert_clean_exits(codes: dict[str, int], logs: dict[str, Path]) -> None:
    """Every process exited 0 and its log has no traceback."""
    for name, code in codes.items():
        text = logs[name].read_text()
        assert code == 0 and "Traceback" not in text, (name, code, text[-2000:])

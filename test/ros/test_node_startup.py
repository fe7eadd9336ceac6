"""The console-script nodes start for real, log their configuration, and exit cleanly on Ctrl-C."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

BIN = Path(sys.executable).parent


def _start(script: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1", RCUTILS_LOGGING_BUFFERED_STREAM="0"),
    )


class _Output:
    """Collects a child's merged output on a thread, so the test can wait for a line with a deadline."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.text = ""
        self._thread = threading.Thread(target=self._pump, args=(proc,), daemon=True)
        self._thread.start()

    def _pump(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.text += line

    def wait_for(self, needle: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while needle not in self.text and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.text

    def finish(self) -> str:
        self._thread.join(timeout=5)
        return self.text


@pytest.mark.parametrize("script", ["irf_planner", "irf_sim_bridge", "irf_state_estimator"])
def test_node_starts_logs_config_and_stops_on_sigint(script: str) -> None:
    proc = _start(script)
    output = _Output(proc)
    try:
        out = output.wait_for("com_height_m=0.8", timeout_s=30.0)
        assert "loaded configuration" in out and "hip_width_m=0.15" in out, out
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=15)
    finally:
        proc.kill()
    out = output.finish()
    assert rc == 0, out
    assert "Traceback" not in out, out


def test_invalid_parameter_override_is_a_one_line_error() -> None:
    proc = _start("irf_planner", "--ros-args", "-p", "gait.steps:=0")
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode != 0
    assert "Traceback" not in out, out
    # The descriptor's range refuses it before the node starts: one line that names the parameter.
    assert out.strip().count("\n") == 0 and "gait.steps" in out and "range" in out, out


def test_cli_help_lists_subcommands() -> None:
    out = subprocess.run([str(BIN / "irf-gait"), "--help"], capture_output=True, text=True, check=True).stdout
    for command in ("plan", "bench", "sim"):
        assert command in out


def test_parameters_are_validated_when_set() -> None:
    from rclpy.parameter import Parameter
    from ros_fixtures import ros_context

    from irf_gait_ros.ros.planner_node import PlannerNode

    with ros_context() as (context, _executor):
        node = PlannerNode(context=context)
        try:
            bad = node.set_parameters([Parameter("gait.step_duration_s", Parameter.Type.DOUBLE, -1.0)])[0]
            assert not bad.successful and "gait.step_duration_s" in bad.reason and "range" in bad.reason
            bad = node.set_parameters([Parameter("gait.radius_m", Parameter.Type.DOUBLE, 0.0)])[0]
            assert not bad.successful and bad.reason == "gait.radius_m must be > 0.0 m, got 0.0"
            read_only = node.set_parameters([Parameter("robot.com_height_m", Parameter.Type.DOUBLE, 0.7)])[0]
            assert not read_only.successful  # the model of the robot does not change under a walk
            good = node.set_parameters([Parameter("gait.steps", Parameter.Type.INTEGER, 6)])[0]
            assert good.successful and node.get_parameter("gait.steps").value == 6
        finally:
            node.destroy_node()


def test_the_planner_node_destroys_its_walk_action_server_with_itself() -> None:
    """rclpy's ``destroy_node`` leaves a node's action servers to the garbage collector; one
    finalized after its context had shut down hung the whole suite (Fast DDS waited for the stopped
    participant's event thread): the planner destroys its own (``destroy_action_endpoints``), and a
    second destroy is harmless."""
    from rclpy.action import ActionServer
    from ros_fixtures import ros_context

    from irf_gait_ros.ros.planner_node import PlannerNode

    with ros_context() as (context, _executor):
        node = PlannerNode(context=context)
        assert any(isinstance(w, ActionServer) for w in node.waitables)
        node.destroy_node()
        assert not any(isinstance(w, ActionServer) for w in node.waitables)
        node.destroy_node()


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_bridge_alone_publishes_its_sensors_from_its_start(mode: str) -> None:
    """Started with no controller, the bridge sets the robot down in its default posture and
    publishes ``joint_states`` (and the other sensors) at the control rate within 5 s, stamps one
    period apart, the robot standing; a hardware interface does not wait for its controller."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy
    from ros_fixtures import BridgeTruth, ros_context, spin_until
    from sensor_msgs.msg import Imu, JointState

    from irf_gait_ros.ros.common import RELIABLE, seconds_of
    from sim_bridge.bridge_node import DIAGNOSTICS_PERIOD_S

    with ros_context() as (context, executor):
        probe = Node("probe", context=context)
        stamps: list[float] = []
        arrivals: list[float] = []
        imu: list[float] = []

        def on_joints(msg: JointState) -> None:
            stamps.append(seconds_of(msg.header.stamp))
            arrivals.append(time.monotonic())

        # A queue of 4 s of states: a probe behind by more than the default 10 (40 ms) dropped states
        # the bridge had sent, and the rate it measured was its own (163-178 Hz in 2 of 6 CI runs).
        deep = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE)
        probe.create_subscription(JointState, "joint_states", on_joints, deep)
        probe.create_subscription(Imu, "imu", lambda m: imu.append(seconds_of(m.header.stamp)), RELIABLE)
        truth = BridgeTruth(probe)
        executor.add_node(probe)
        started = time.monotonic()
        proc = _start("irf_sim_bridge", "--ros-args", "-p", f"mode:={mode}")
        output = _Output(proc)
        try:
            assert spin_until(executor, lambda: len(stamps) > 0, 30.0), output.text[-2000:]
            first_s = arrivals[0] - started
            mark = len(stamps)
            end = time.monotonic() + 1.0
            spin_until(executor, lambda: time.monotonic() > end, 5.0)
            # The bridge's own count of the states it stepped and published, one report to the next
            # (DIAGNOSTICS_PERIOD_S apart on its clock): the probe's arrival rate is the probe's
            # own when it falls behind (171 Hz in the CI run of 7558f62, its queue kept every state).
            assert truth.refresh(executor, 5.0)
            steps_before = int(truth.values["steps"])
            assert truth.refresh(executor, 5.0)
            published_hz = (int(truth.values["steps"]) - steps_before) / DIAGNOSTICS_PERIOD_S
        finally:
            executor.remove_node(probe)
            probe.destroy_node()
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=15)
    out = output.finish()
    assert rc == 0 and "Traceback" not in out, out[-2000:]
    assert first_s < 5.0, first_s
    window = np.array(stamps[mark:])
    assert published_hz > 200.0, (published_hz, truth.timing())  # 250 Hz, less the machine's hiccups
    gaps = np.diff(window)
    assert np.median(gaps) == pytest.approx(0.004, abs=1e-6) and gaps.min() > 0.0
    assert imu and truth.lowest_com_m > 0.75, truth.values  # the robot stands
    assert "standing by in the default posture" in out


def _scheduling(tid: int) -> tuple[int, int]:
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


def test_a_real_time_stack_runs_every_thread_under_sched_fifo_and_its_planning_worker_below() -> None:
    """``rt_priority`` N: the spin under SCHED_FIFO at N, every other thread of the process (the
    middleware's) at N - 1, and the worker that plans a change beside the cycle back on the normal
    scheduler at nice 19, whatever it inherited."""
    proc = _start("irf_robot_stack", "--ros-args", "-p", "rt_priority:=10")
    output = _Output(proc)
    try:
        out = output.wait_for("SCHED_FIFO", timeout_s=60.0)
        if "no SCHED_FIFO" in out:
            pytest.skip("this user may not use SCHED_FIFO")
        assert "spinning under SCHED_FIFO, priority 10" in out, out[-2000:]
        threads = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")]
        assert len(threads) > 3  # the spin and the middleware's own threads
        policies = {tid: _scheduling(tid) for tid in threads}
        assert policies.pop(proc.pid) == (os.SCHED_FIFO, 10)
        # Threads the spin started since (the worker's pipe threads) inherit its priority.
        assert set(policies.values()) <= {(os.SCHED_FIFO, 9), (os.SCHED_FIFO, 10)}, policies
        names = {tid: Path(f"/proc/{proc.pid}/task/{tid}/comm").read_text().strip() for tid in policies}
        middleware = [tid for tid, name in names.items() if name.startswith("dds.")]
        assert middleware and all(policies[tid] == (os.SCHED_FIFO, 9) for tid in middleware), names
        deadline = time.monotonic() + 30.0
        children: list[int] = []
        listing = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        while not children and time.monotonic() < deadline:
            children = [int(c) for c in listing.read_text().split()]
            time.sleep(0.1)
        assert children, "no planning worker"
        time.sleep(1.0)  # its first instruction lowers it; give it the time to start
        for child in children:
            assert _scheduling(child) == (os.SCHED_OTHER, 0)
            assert os.getpriority(os.PRIO_PROCESS, child) == 19
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=15)
    finally:
        proc.kill()
    out = output.finish()
    assert rc == 0 and "Traceback" not in out, out[-2000:]

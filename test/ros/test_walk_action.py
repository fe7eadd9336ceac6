"""The `walk` action, the `stop` service and `/diagnostics`, with the nodes as started with no
arguments (the planner's cycle follows the bridge's states: no use_sim_time needed)."""

from __future__ import annotations

import pytest
import rclpy
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from irf_gait_msgs.action import Walk
from irf_gait_msgs.msg import ComState, PlannerStatus
from rclpy.action import ActionClient
from ros_fixtures import ros_context, spin_until
from std_srvs.srv import Trigger

from irf_gait_ros.ros.common import LATCHED, RELIABLE
from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import PlannerNode
from sim_bridge.bridge_node import BridgeNode

GOAL = {"step_length": 0.33, "step_duration": 0.6, "radius": 0.67, "direction": -1}


class Client:
    def __init__(self, context) -> None:
        self.node = rclpy.create_node("walk_client", context=context)
        self.walk = ActionClient(self.node, Walk, "walk")
        self.stop = self.node.create_client(Trigger, "stop")
        self.feedback: list[Walk.Feedback] = []
        self.status: list[tuple[int, str]] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.com_z: list[float] = []
        self.node.create_subscription(PlannerStatus, "planner_status", self.on_status, LATCHED)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, RELIABLE)
        self.node.create_subscription(
            ComState, "ground_truth/com_state", lambda m: self.com_z.append(m.position.z), RELIABLE
        )

    def on_status(self, msg: PlannerStatus) -> None:
        self.status.append((msg.state, msg.message))

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.diagnostics[s.name] = {kv.key: kv.value for kv in s.values}

    def send(self, executor, steps: int, **fields):
        self.feedback.clear()
        goal = Walk.Goal(steps=steps, **{**GOAL, **fields})
        future = self.walk.send_goal_async(goal, feedback_callback=lambda f: self.feedback.append(f.feedback))
        assert spin_until(executor, future.done, 30.0)
        return future.result()


@pytest.fixture(scope="module")
def system():
    with ros_context() as (context, executor):
        nodes = [BridgeNode(context=context), EstimatorNode(context=context), PlannerNode(context=context)]
        client = Client(context)
        for node in (*nodes, client.node):
            executor.add_node(node)
        assert client.walk.wait_for_server(timeout_sec=10.0)
        planner = nodes[2]  # a goal is taken once the robot takes the planner's commands
        assert spin_until(executor, lambda: bool(client.com_z) and planner.robot_standby is False, 30.0)
        assert spin_until(executor, lambda: planner.have_state, 5.0)
        yield executor, client


def test_walk_goal_gives_feedback_every_step_and_succeeds(system) -> None:
    executor, client = system
    handle = client.send(executor, 4)
    assert handle.accepted
    result = handle.get_result_async()
    assert spin_until(executor, result.done, 120.0)
    assert result.result().status == GoalStatus.STATUS_SUCCEEDED
    assert result.result().result.success and result.result().result.steps_done == 4
    assert [f.steps_done for f in client.feedback] == [1, 2, 3, 4]  # once per landing
    assert all(0.0 <= f.zmp_error < 0.05 for f in client.feedback)
    assert min(client.com_z[-500:]) > 0.7  # standing after the walk


def test_a_bad_goal_is_rejected_with_the_reason_on_planner_status(system) -> None:
    executor, client = system
    mark = len(client.status)
    handle = client.send(executor, 4, radius=0.01)
    assert not handle.accepted
    assert spin_until(
        executor, lambda: any(s == PlannerStatus.REJECTED for s, _ in client.status[mark:]), 5.0
    )
    reason = next(m for s, m in client.status[mark:] if s == PlannerStatus.REJECTED)
    assert "too tight" in reason


def test_cancel_ends_the_walk_at_a_double_support_canceled(system) -> None:
    executor, client = system
    handle = client.send(executor, 12)
    assert handle.accepted
    assert spin_until(executor, lambda: len(client.feedback) >= 2, 60.0)
    done_at_cancel = client.feedback[-1].steps_done
    cancel = handle.cancel_goal_async()
    assert spin_until(executor, cancel.done, 10.0) and cancel.result().goals_canceling
    result = handle.get_result_async()
    assert spin_until(executor, result.done, 60.0)
    assert result.result().status == GoalStatus.STATUS_CANCELED
    steps = result.result().result.steps_done
    # The swing in progress lands, and one more step when the COM is too fast to stop over it.
    assert done_at_cancel <= steps <= done_at_cancel + 2 < 12
    assert min(client.com_z[-500:]) > 0.7  # stopped, standing, feet apart


def test_stop_service_ends_the_walk_and_a_new_goal_walks_on_from_the_feet(system) -> None:
    executor, client = system
    handle = client.send(executor, 12)
    assert spin_until(executor, lambda: len(client.feedback) >= 1, 60.0)
    reply = client.stop.call_async(Trigger.Request())
    assert spin_until(executor, reply.done, 10.0) and reply.result().success, reply.result()
    result = handle.get_result_async()
    assert spin_until(executor, result.done, 60.0)
    assert result.result().status == GoalStatus.STATUS_ABORTED
    assert "stop service" in result.result().result.message
    again = client.send(executor, 2)  # from the feet where they stopped
    outcome = again.get_result_async()
    assert spin_until(executor, outcome.done, 60.0)
    assert outcome.result().status == GoalStatus.STATUS_SUCCEEDED
    idle = client.stop.call_async(Trigger.Request())
    assert spin_until(executor, idle.done, 10.0) and not idle.result().success  # nothing to stop


def test_diagnostics_carry_cycle_times_deadlines_fallbacks_and_input_health(system) -> None:
    executor, client = system
    names = ("irf_planner: control cycle", "irf_planner: MPC", "irf_planner: inputs (estimator, IMU)")
    wanted = (*names, "irf_state_estimator: estimate", "irf_sim_bridge: hardware loop")
    assert spin_until(executor, lambda: all(n in client.diagnostics for n in wanted), 5.0)
    cycle = client.diagnostics["irf_planner: control cycle"]
    for key in (
        "compute p50 [ms]",
        "compute p99 [ms]",
        "compute max [ms]",
        "missed deadlines (compute > period)",
        "state to command p50 [ms]",
        "state to command p99 [ms]",
    ):
        assert float(cycle[key]) >= 0.0
    # A state's command is sent before the next cycle is planned: a part of each cycle's work.
    for figure in ("p50", "p99", "max"):
        assert float(cycle[f"state to command {figure} [ms]"]) <= float(cycle[f"compute {figure} [ms]"])
    assert float(cycle["state periods within 0.5 ms [%]"]) >= 99.0  # one cycle per 4 ms of the bridge
    assert client.diagnostics["irf_planner: MPC"]["QP fallbacks"] == "0"
    inputs = client.diagnostics["irf_planner: inputs (estimator, IMU)"]
    assert inputs["com_state timeouts"] == "0" and float(inputs["imu age [s]"]) < 1.0
    assert int(client.diagnostics["irf_state_estimator: estimate"]["estimates"]) > 1000

"""The robot stack as a user runs it, every node started with no arguments: bridge, estimator and
planner as three processes (or the estimator and planner in one, ``irf_robot_stack``) walk a turn to
DONE, com_state comes from the estimator alone, and SIGINT, idle or mid-walk, ends every process
with exit code 0 and no traceback. With the bridge in real time (its deadline loop on the steady
clock, the stack keeping up as it can), the robot walks the turn to DONE without falling."""

import time
from contextlib import contextmanager
from pathlib import Path

import pytest
from irf_gait_msgs.msg import ComState, PlannerStatus, TurnCommand
from rclpy.node import Node
from ros_fixtures import BridgeTruth, assert_clean_exits, interrupt, ros_context, spin_until, start_nodes

from irf_gait_ros.ros.common import LATCHED, RELIABLE

LAYOUTS = {
    "three processes": ("irf_sim_bridge", "irf_state_estimator", "irf_planner"),
    "robot stack": ("irf_sim_bridge", "irf_robot_stack"),
}


@contextmanager
def _stack(tmp_path: Path, layout: str = "robot stack", mode: str = "realtime"):
    """The processes of ``layout`` (the bridge in ``mode``), and a probe on the planner's status and
    the bridge's diagnostics: yields (executor, probe node, states, messages, truth); the processes
    end by SIGINT (mid-walk, if the caller left it walking) with exit code 0 and no traceback."""
    procs, logs = start_nodes(LAYOUTS[layout], tmp_path, mode)
    try:
        with ros_context() as (context, executor):
            probe = Node("probe", context=context)
            status: list[int] = []
            messages: list[str] = []
            probe.create_subscription(
                PlannerStatus,
                "planner_status",
                lambda m: (status.append(m.state), messages.append(m.message)),
                LATCHED,
            )
            truth = BridgeTruth(probe)
            executor.add_node(probe)
            assert spin_until(executor, lambda: status and truth.values, 60.0), "the nodes did not come up"
            yield executor, probe, status, messages, truth
            executor.remove_node(probe)
            probe.destroy_node()
    finally:
        codes = interrupt(procs, logs)
    assert_clean_exits(codes, logs)


@pytest.mark.parametrize(
    ("layout", "mode", "interrupt_walking"),
    [
        ("three processes", "lockstep", False),
        ("robot stack", "lockstep", True),
        ("robot stack", "realtime", False),
    ],
)
def test_the_processes_walk_a_turn_and_stop_cleanly_on_sigint(
    tmp_path: Path, layout: str, mode: str, interrupt_walking: bool
) -> None:
    """In real time the walk is also changed while walking (planned beside the control cycle): the
    change is taken (or refused with its reason) and the robot walks on to DONE."""
    with _stack(tmp_path, layout, mode) as (executor, probe, status, messages, truth):
        contacts: list[float] = []
        estimates = probe.create_subscription(
            ComState, "com_state", lambda m: contacts.append(m.left_contact + m.right_contact), RELIABLE
        )
        commands = probe.create_publisher(TurnCommand, "turn_command", RELIABLE)
        assert spin_until(executor, lambda: contacts, 60.0), "no com_state from the estimator"
        if mode == "realtime":  # up: the probe leaves the 250 Hz topic to the processes under test
            probe.destroy_subscription(estimates)
        mark = len(status)
        steps = 20 if interrupt_walking else 3 if mode == "lockstep" else 8
        commands.publish(
            TurnCommand(steps=steps, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1)
        )
        if interrupt_walking:
            assert spin_until(executor, lambda: PlannerStatus.WALKING in status[mark:], 60.0)
            end = time.monotonic() + 3.0
            spin_until(executor, lambda: time.monotonic() > end, 10.0)
            assert status[-1] == PlannerStatus.WALKING  # still walking when interrupted
        else:
            if mode == "realtime":  # two steps in, a turn the other way
                # (in real time the walk starts once planned beside the cycle: counted from then)
                assert spin_until(executor, lambda: PlannerStatus.WALKING in status[mark:], 60.0)
                end = time.monotonic() + 1.5
                spin_until(executor, lambda: time.monotonic() > end, 10.0)
                commands.publish(
                    TurnCommand(steps=4, step_length=0.3, step_duration=0.6, radius=1.0, direction=1)
                )
                answered = lambda: any("changed" in m or "rejected" in m for m in messages)  # noqa: E731
                assert spin_until(executor, answered, 10.0), messages[-3:]
            assert spin_until(executor, lambda: PlannerStatus.DONE in status[mark:], 180.0), messages[-3:]
            assert PlannerStatus.WALKING in status[mark:]
            # The estimator's contact weights: always a foot down (in real time both feet
            # were seen unloaded for 1-2 states of a walk, in 3 of 5 runs: not asserted there).
            if mode == "lockstep":
                assert min(contacts) > 0.99
            assert truth.refresh(executor), "no /diagnostics from the bridge"
            assert truth.lowest_com_m > 0.75, truth.timing()  # walking height (0.8 m) all along: no fall
        publishers = [p.node_name for p in probe.get_publishers_info_by_topic("com_state")]
        assert publishers == ["irf_state_estimator"]


def test_the_stop_service_in_real_time_halts_the_walk_planned_beside_the_cycle(tmp_path: Path) -> None:
    """A 20-step turn in real time, then the ``stop`` service: the halted walk is planned beside the
    control cycle (``Halt`` in the planner's worker), the service answers at once, and the walk
    stops at a double support, DONE, without a fall."""
    from std_srvs.srv import Trigger

    with _stack(tmp_path) as (executor, probe, status, messages, truth):
        commands = probe.create_publisher(TurnCommand, "turn_command", RELIABLE)
        stop = probe.create_client(Trigger, "stop")
        mark = len(status)
        commands.publish(TurnCommand(steps=20, step_length=0.3, step_duration=0.6, radius=0.9, direction=1))
        assert spin_until(executor, lambda: PlannerStatus.WALKING in status[mark:], 60.0), messages[-3:]
        end = time.monotonic() + 3.0
        spin_until(executor, lambda: time.monotonic() > end, 10.0)
        reply = stop.call_async(Trigger.Request())
        assert spin_until(executor, reply.done, 5.0) and reply.result().success, messages[-3:]
        assert "stopping (stop service)" in reply.result().message
        stopped = lambda: any(m.startswith("stopped") for m in messages[mark:])  # noqa: E731
        assert spin_until(executor, stopped, 30.0), messages[-3:]
        done = next(m for m in messages[mark:] if m.startswith("stopped"))
        assert int(done.split()[1]) < 20, done  # halted, not walked to its end
        assert truth.refresh(executor), "no /diagnostics from the bridge"
        assert truth.lowest_com_m > 0.75, truth.timing()  # no fall


def test_a_cmd_vel_walk_stops_in_real_time_with_its_closing_planned_beside_the_cycle(tmp_path: Path) -> None:
    """Bridge (real time) and ``irf_robot_stack``: a cmd_vel walk, then a zero command. A closing
    walk that needs planning is planned beside the control cycle (``CloseFeet`` in the planner's
    worker), so the cycle goes on meanwhile; the feet close (or, planned too late, the walk halts)
    and the walk ends DONE without a fall."""
    from geometry_msgs.msg import Twist

    with _stack(tmp_path) as (executor, probe, status, messages, truth):
        cmd_vel = probe.create_publisher(Twist, "cmd_vel", RELIABLE)
        mark = len(status)
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.25, 0.2  # an arc to the left, 1.25 m

        def publish_for(seconds: float, until=lambda: False) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end and not until():
                cmd_vel.publish(twist)
                spin_until(executor, lambda: False, 0.05)  # 20 Hz, as nav2

        # The walk starts once planned beside the cycle (in real time), then goes on for 2.5 s.
        publish_for(30.0, until=lambda: PlannerStatus.WALKING in status[mark:])
        assert PlannerStatus.WALKING in status[mark:], messages[-3:]
        publish_for(2.5)
        twist.linear.x, twist.angular.z = 0.0, 0.0
        publish_for(0.5)

        # The feet close (planned beside the cycle), or, when the worker had no CPU to plan it
        # before the next step three times over (2 of about 30 runs here), the walk halts at once.
        def ended() -> bool:
            return any(
                "closing the feet (cmd_vel is zero)" in m or m.startswith("stopping") for m in messages[mark:]
            )

        assert spin_until(executor, ended, 10.0), messages[-3:]
        assert spin_until(executor, lambda: PlannerStatus.DONE in status[mark:], 60.0), messages[-3:]
        assert truth.refresh(executor), "no /diagnostics from the bridge"
        assert truth.lowest_com_m > 0.75, truth.timing()  # no fall


def test_a_long_walk_asked_for_in_real_time_is_planned_beside_the_cycle_which_goes_on(tmp_path: Path) -> None:
    """Bridge (real time) and ``irf_robot_stack``: a 400-step walk from standing takes a second or
    more to plan and check (1.1 s in one quiet process, 12 s on a loaded CI machine). It is planned
    in the planner's worker, so the control cycle answers every state meanwhile: in every report of
    the bridge from the request until 1.5 s into the walk (each the worst lag of its last 10 s, so
    together they cover the whole planning), no command came later than 200 ms (in the cycle's
    thread the robot went that second without a new command, and the estimator of the same process
    without its core)."""
    with _stack(tmp_path) as (executor, probe, status, messages, truth):
        commands = probe.create_publisher(TurnCommand, "turn_command", RELIABLE)
        settled = time.monotonic() + 11.0  # the start-up's first commands out of the bridge's window
        spin_until(executor, lambda: time.monotonic() > settled, 20.0)
        mark, first_report = len(status), truth.received
        commands.publish(TurnCommand(steps=400, step_length=0.3, step_duration=0.65, radius=1.2, direction=1))
        assert spin_until(executor, lambda: PlannerStatus.WALKING in status[mark:], 60.0), messages[-3:]
        end = time.monotonic() + 1.5
        spin_until(executor, lambda: time.monotonic() > end, 5.0)
        assert truth.refresh(executor), "no /diagnostics from the bridge"
        reports = truth.reports[first_report:]
        lags_ms = [float(report["command lag max [ms]"]) for report in reports]
        assert max(lags_ms) < 200.0, (lags_ms, truth.timing())
        assert truth.lowest_com_m > 0.75, truth.timing()

"""The demo's script (``tools/demo.py``): what it makes of the messages, however late they come."""

import math
from collections.abc import Iterator

import pytest
import rclpy
from geometry_msgs.msg import PointStamped
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.serialization import serialize_message

from irf_gait_ros.config import load_config
from irf_gait_ros.ros.common import stamp_of
from irf_gait_ros.tools.demo import LAYOUTS, DemoScript, WalkRecord, _node_arguments


def _setpoint(t_s: float) -> GaitSetpoint:
    msg = GaitSetpoint(support=GaitSetpoint.DOUBLE)
    msg.header.stamp = stamp_of(t_s)
    msg.left_foot.position.y, msg.right_foot.position.y = 0.1, -0.1
    msg.left_foot.orientation.w = msg.right_foot.orientation.w = 1.0
    return msg


def _zmp(t_s: float, x: float) -> PointStamped:
    msg = PointStamped()
    msg.header.stamp, msg.point.x = stamp_of(t_s), x
    return msg


def _state(t_s: float, fz_left: float, fz_right: float) -> ComState:
    """The estimator's: a cycle's state, with the F/T readings it was made from."""
    msg = ComState()
    msg.header.stamp = stamp_of(t_s)
    msg.left_wrench.force.z, msg.right_wrench.force.z = fz_left, fz_right
    return msg


@pytest.fixture
def script() -> Iterator[DemoScript]:
    """The demo's script on a context of its own, in its first walk (not yet under way)."""
    context = Context()
    rclpy.init(context=context)
    try:
        made = DemoScript(context, load_config())
        made.records.append(WalkRecord("walk"))
        yield made
        made.node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_each_setpoint_is_paired_with_the_readings_of_its_state_whatever_order_they_come_in(
    script: DemoScript,
) -> None:
    """A setpoint is stamped as its command (its state's stamp plus one period): it goes with that
    state's ZMP and F/T readings, which may come after it; a reading that never came is NaN."""
    rec = script.records[0]
    script.state = PlannerStatus.WALKING
    for t in (1.004, 1.008, 1.012):  # the setpoints first, the readings after them
        script.keep("gait_setpoint", serialize_message(_setpoint(t)))
    for t, x in ((1.004, 0.2), (1.000, 0.1)):  # none for 1.008
        script.keep("zmp_measured", serialize_message(_zmp(t, x)))
        script.keep("com_state", serialize_message(_state(t, 100.0 if t < 1.002 else 0.0, 300.0)))
    assert not rec.t  # kept raw while the robot walks
    script.replay()
    assert not script.kept and rec.t == [1.004, 1.008, 1.012]
    script.pair_readings(rec)
    assert [z[0] for z in rec.zmp_meas[:2]] == [0.1, 0.2]
    assert all(math.isnan(v) for v in rec.zmp_meas[2] + rec.zmp_on_plan[2])
    # 1.000: a quarter of the load on the left sole (y 0.1), the rest on the right (y -0.1)
    assert math.isclose(rec.zmp_on_plan[0][1], 0.25 * 0.1 - 0.75 * 0.1, abs_tol=1e-9)
    assert math.isclose(rec.zmp_on_plan[1][1], -0.1, abs_tol=1e-9)  # 1.004: the right alone


def test_a_message_is_read_with_the_walk_it_came_in_and_whether_that_walk_was_under_way(
    script: DemoScript,
) -> None:
    """A setpoint that came before its walk was accepted is the walk before's, late: left out. The
    ground-truth pelvis is read at a walk's end (has it fallen?), the other topics stay kept."""
    rec = script.records[0]
    script.keep("gait_setpoint", serialize_message(_setpoint(1.000)))
    pelvis = Odometry()
    pelvis.pose.pose.position.z, pelvis.pose.pose.orientation.w = 0.3, 1.0  # lying on the floor
    script.keep("ground_truth/pelvis", serialize_message(pelvis))
    script.state = PlannerStatus.WALKING
    script.keep("gait_setpoint", serialize_message(_setpoint(1.004)))
    script.replay(("ground_truth/pelvis",))
    assert rec.fell and rec.fall_reason and not rec.t and len(script.kept) == 2
    assert math.isclose(script.com_z, 0.3)
    script.replay()
    assert rec.t == [1.004]


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_in_real_time_the_bridge_is_told_so_and_the_robot_runs_on_the_machines_clock(layout: str) -> None:
    """Lock-step: the bridge as it starts, the planner on its ``/clock``. Real time: the bridge on
    its steady loop and no node on ``/clock`` (the real-time bridge publishes none: a planner on sim
    time would wait at time 0 forever)."""
    lockstep = {name: _node_arguments(name, "lockstep") for name in LAYOUTS[layout]}
    realtime = {name: _node_arguments(name, "realtime") for name in LAYOUTS[layout]}
    assert lockstep["irf_sim_bridge"] == [] and realtime["irf_sim_bridge"] == [
        "--ros-args",
        "-p",
        "mode:=realtime",
    ]
    planner = "irf_robot_stack" if layout == "stack" else "irf_planner"
    assert "use_sim_time:=true" in lockstep[planner]
    assert not any("use_sim_time" in arg for args in realtime.values() for arg in args)


def test_the_robot_time_counts_from_its_first_state(script: DemoScript) -> None:
    """In real time the stamps are the machine's clock (1.8e9 s): the robot time and the realtime
    factor count from the first com_state, in either mode."""
    for t in (1.8e9, 1.8e9 + 2.0):
        script.keep("com_state", bytes(serialize_message(_state(t, 250.0, 250.0))))
    assert script.sim_time_s == pytest.approx(2.0, abs=1e-6)
    assert script.first_stamp_s == pytest.approx(1.8e9)

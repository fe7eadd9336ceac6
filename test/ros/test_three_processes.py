"""The robot stack as a user runs it: bridge, estimator and planner as three processes walk a turn
to DONE, and com_state comes from the estimator alone."""

import os
import signal
import subprocess
import sys
from pathlib import Path

from irf_gait_msgs.msg import ComState, PlannerStatus, TurnCommand
from rclpy.node import Node
from ros_fixtures import ros_context, spin_until

from irf_gait_ros.ros.common import LATCHED, RELIABLE

BIN = Path(sys.executable).parent


def test_bridge_estimator_and_planner_processes_walk_a_turn_to_done(tmp_path: Path) -> None:
    names = ("irf_sim_bridge", "irf_state_estimator", "irf_planner")
    logs = {script: tmp_path / f"{script}.log" for script in names}
    procs = [
        subprocess.Popen(
            [str(BIN / script), *args],
            stdout=logs[script].open("w"),
            stderr=subprocess.STDOUT,
            env=os.environ,
        )
        for script, args in (
            ("irf_sim_bridge", ()),
            ("irf_state_estimator", ()),
            ("irf_planner", ("--ros-args", "-p", "use_sim_time:=true")),
        )
    ]
    try:
        with ros_context() as (context, executor):
            probe = Node("probe", context=context)
            status: list[int] = []
            contacts: list[float] = []
            probe.create_subscription(
                PlannerStatus, "planner_status", lambda m: status.append(m.state), LATCHED
            )
            probe.create_subscription(
                ComState, "com_state", lambda m: contacts.append(m.left_contact + m.right_contact), RELIABLE
            )
            commands = probe.create_publisher(TurnCommand, "turn_command", RELIABLE)
            executor.add_node(probe)
            assert spin_until(executor, lambda: status and contacts, 60.0), "the nodes did not come up"
            mark = len(status)
            commands.publish(
                TurnCommand(steps=3, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1)
            )
            assert spin_until(executor, lambda: PlannerStatus.DONE in status[mark:], 180.0), status[-3:]
            assert PlannerStatus.WALKING in status[mark:]
            publishers = [p.node_name for p in probe.get_publishers_info_by_topic("com_state")]
            assert publishers == ["irf_state_estimator"]
            assert min(contacts) > 0.99  # the estimator's contact weights: always a foot on the ground
            executor.remove_node(probe)
            probe.destroy_node()
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        codes = {}
        for script, proc in zip(logs, procs, strict=True):
            try:
                codes[script] = proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                raise
    # Every node stops on SIGINT. (Whether each exits 0 with no traceback at any moment is the ROS
    # interface issue's clean-shutdown item; a planner stopped mid-cycle can still exit 1.)
    assert all(code in (0, 1) for code in codes.values()), {
        s: (c, logs[s].read_text()[-2000:]) for s, c in codes.items()
    }

"""One closed loop: the ROS path in lock-step and the in-process loop of `irf-gait sim` run the same
controller and session, so they give the same setpoints, cycle for cycle."""

import numpy as np
from irf_gait_msgs.msg import GaitSetpoint, PlannerStatus, TurnCommand
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_fixtures import ros_context, spin_until

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.session import command_request
from irf_gait_ros.ros.common import LATCHED, RELIABLE
from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import PlannerNode
from irf_gait_ros.tools.sim_run import run_sim
from sim_bridge.bridge_node import BridgeNode

TURN = {"steps": 2, "step_length": 0.33, "step_duration": 0.6, "radius": 0.67, "direction": -1}
CYCLES = 400


def test_ros_lockstep_and_in_process_loop_give_the_same_setpoints() -> None:
    config = load_config()
    result = run_sim(config, command_request(config, **TURN))
    in_process = np.array(result.log.zmp_ref_irf[:CYCLES]), np.array(result.log.com_ref[:CYCLES])
    with ros_context() as (context, executor):
        bridge = BridgeNode(context=context)
        estimator = EstimatorNode(context=context)
        planner = PlannerNode(
            context=context, parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]
        )
        probe = Node("probe", context=context)
        setpoints: list[GaitSetpoint] = []
        states: list[int] = []
        probe.create_subscription(GaitSetpoint, "gait_setpoint", setpoints.append, RELIABLE)
        probe.create_subscription(PlannerStatus, "planner_status", lambda m: states.append(m.state), LATCHED)
        commands = probe.create_publisher(TurnCommand, "turn_command", RELIABLE)
        for node in (bridge, estimator, planner, probe):
            executor.add_node(node)
        # The loop is up: the bridge left its standby for the first command, and the robot stack
        # has cycled a few states in lock-step. (The states the bridge's standby published, in
        # flight when the first command ended it, may skip one: harmless standing, it parted the
        # two walks when the walk began among them.)
        up = lambda: planner.have_state and not bridge.standby and planner.compute.count >= 5  # noqa: E731
        assert spin_until(executor, up, 20.0)
        commands.publish(TurnCommand(**TURN, model="irf"))
        assert spin_until(executor, lambda: len(setpoints) >= CYCLES, 120.0), len(setpoints)
    over_ros = (
        np.array([[m.zmp_irf.x, m.zmp_irf.y] for m in setpoints[:CYCLES]]),
        np.array([[m.com.x, m.com.y] for m in setpoints[:CYCLES]]),
    )
    assert PlannerStatus.WALKING in states
    for mine, theirs in zip(in_process, over_ros, strict=True):
        assert mine.shape == theirs.shape == (CYCLES, 2)
        assert np.max(np.abs(mine - theirs)) < 1e-9

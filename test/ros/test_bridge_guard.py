"""The bridge guards the robot as a hardware interface does: joint commands past the limits, not
finite or malformed are refused (throttled warnings), the last valid command is kept, and the
standing robot stays standing."""

import math

import numpy as np
from irf_gait_msgs.msg import ComState
from rclpy.node import Node
from ros_fixtures import ros_context, spin_until
from sensor_msgs.msg import JointState

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.robot.interface import JointCommand
from irf_gait_ros.robot.limits import JointLimits
from irf_gait_ros.ros.common import RELIABLE
from sim_bridge.bridge_node import BridgeNode

CONFIG = load_config()


def test_limits_clamp_within_the_tolerance_and_refuse_beyond() -> None:
    limits = JointLimits.of(CONFIG)
    n = len(limits.names)
    base = JointCommand(np.zeros(n), np.zeros(n), np.zeros(n))
    efforts = np.zeros(n)
    efforts[0] = limits.effort[0] * 1.03  # 3 % past: clamped
    clamped, reason = limits.guard(JointCommand(base.positions, base.velocities, efforts))
    assert reason == "" and clamped.efforts[0] == limits.effort[0]
    positions = np.zeros(n)
    positions[3] = 1e6
    refused, reason = limits.guard(JointCommand(positions, base.velocities, base.efforts))
    assert refused is None and limits.names[3] in reason and "position" in reason
    velocities = np.full(n, math.nan)
    assert limits.guard(JointCommand(base.positions, velocities, base.efforts))[0] is None


def test_bad_commands_sent_straight_to_the_bridge_leave_the_robot_standing() -> None:
    stand = GaitController(CONFIG).standing_command().joints
    names = JointLimits.of(CONFIG).names
    with ros_context() as (context, executor):
        bridge = BridgeNode(context=context)
        probe = Node("probe", context=context)
        heights: list[float] = []
        probe.create_subscription(
            ComState, "ground_truth/com_state", lambda m: heights.append(m.position.z), RELIABLE
        )
        pub = probe.create_publisher(JointState, "joint_commands", RELIABLE)
        for node in (bridge, probe):
            executor.add_node(node)

        def send(positions, velocities=None, efforts=None, joint_names=names) -> None:
            velocities = stand.velocities if velocities is None else velocities
            efforts = stand.efforts if efforts is None else efforts
            msg = JointState(name=list(joint_names), position=[float(v) for v in positions])
            msg.velocity, msg.effort = [float(v) for v in velocities], [float(v) for v in efforts]
            pub.publish(msg)

        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0)
        send(stand.positions)  # placed in the standing posture
        assert spin_until(executor, lambda: bridge.sample is not None and heights, 20.0)
        for _ in range(50):  # it stands on the valid command
            send(stand.positions)
            spin_until(executor, lambda: False, 0.005)
        knee = np.where(np.arange(len(names)) == 3, 1e6, stand.positions)  # a knee at 1e6 rad
        bad = [
            lambda: send(knee),
            lambda: send(np.full(len(names), math.nan)),
            lambda: send(stand.positions, efforts=stand.efforts * 1e3),  # efforts far past the limits
            lambda: send(stand.positions[:5], stand.velocities[:5], stand.efforts[:5], names[:4]),  # lengths
            lambda: send(stand.positions[:1], stand.velocities[:1], stand.efforts[:1], ["no_such_joint"]),
        ]
        for k in range(100):  # one at a time: each is refused, and the robot goes on with the last valid one
            before = bridge.refused
            bad[k % len(bad)]()
            assert spin_until(executor, lambda b=before: bridge.refused > b, 5.0), k
        assert np.allclose(bridge.targets, stand.positions)  # the last valid command is held
        spin_until(executor, lambda: False, 0.5)
        assert min(heights[-200:]) > CONFIG.robot.com_height_m - 0.02  # still standing

"""follow_path: an S-curve published as nav_msgs/Path is walked to DONE over ROS, left and right
turns in one walk, the COM along the path."""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from irf_gait_msgs.msg import ComState, PlannerStatus
from nav_msgs.msg import Path
from ros_fixtures import ros_context, spin_until

from irf_gait_ros.ros.common import LATCHED, RELIABLE
from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import PlannerNode
from irf_gait_ros.tools.cli import read_waypoints
from sim_bridge.bridge_node import BridgeNode

S_CURVE = FilePath(__file__).resolve().parents[2] / "docs" / "paths" / "s_curve.csv"


def test_an_s_curve_on_follow_path_is_walked_to_done() -> None:
    waypoints = np.array(read_waypoints(S_CURVE))
    with ros_context() as (context, executor):
        nodes = [BridgeNode(context=context), EstimatorNode(context=context), PlannerNode(context=context)]
        probe = rclpy.create_node("path_probe", context=context)
        status: list[tuple[int, str]] = []
        com: list[np.ndarray] = []
        probe.create_subscription(
            PlannerStatus, "planner_status", lambda m: status.append((m.state, m.message)), LATCHED
        )
        probe.create_subscription(
            ComState,
            "ground_truth/com_state",
            lambda m: com.append([m.position.x, m.position.y, m.position.z]),
            RELIABLE,
        )
        pub = probe.create_publisher(Path, "follow_path", RELIABLE)
        for node in (*nodes, probe):
            executor.add_node(node)
        assert spin_until(executor, lambda: len(com) > 10, 30.0)
        msg = Path()
        msg.header.frame_id = "world"
        for x, y in waypoints:
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            msg.poses.append(pose)
        mark = len(status)
        pub.publish(msg)
        assert spin_until(executor, lambda: any(s == PlannerStatus.DONE for s, _ in status[mark:]), 120.0), (
            status[-3:]
        )
    walking = next(m for s, m in status[mark:] if s == PlannerStatus.WALKING)
    assert "along a path" in walking
    trace = np.array(com)
    assert trace[:, 2].min() > 0.7  # it did not fall
    from scipy.spatial import cKDTree

    dense = np.array(
        [
            np.interp(np.linspace(0, len(waypoints) - 1, 2000), np.arange(len(waypoints)), waypoints[:, k])
            for k in range(2)
        ]
    ).T
    distance, _ = cKDTree(dense).query(trace[:, :2])
    assert distance.mean() < 0.06  # the COM along the S-curve
    assert np.linalg.norm(trace[-1, :2] - waypoints[-1]) < 0.5  # it got (near) the end

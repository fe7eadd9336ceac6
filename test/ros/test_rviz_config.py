"""config/irf_gait.rviz: valid YAML whose displays watch topics the nodes really publish."""

from __future__ import annotations

from pathlib import Path

import yaml
from ros_fixtures import ros_context

from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import PlannerNode

RVIZ = Path(__file__).resolve().parents[2] / "config" / "irf_gait.rviz"


def test_rviz_displays_watch_the_planner_topics_in_the_world_frame() -> None:
    layout = yaml.safe_load(RVIZ.read_text())
    manager = layout["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "world"
    topics = {d["Class"]: d["Topic"]["Value"] for d in manager["Displays"] if "Topic" in d and d["Enabled"]}
    assert topics["rviz_default_plugins/Path"] == "/planned_com_path"
    assert topics["rviz_default_plugins/MarkerArray"] == "/footprints"
    with ros_context() as (context, _):
        planner, estimator = PlannerNode(context=context), EstimatorNode(context=context)
        published = {name: types for name, types in planner.get_topic_names_and_types()}
        assert published["/planned_com_path"] == ["nav_msgs/msg/Path"]
        assert published["/footprints"] == ["visualization_msgs/msg/MarkerArray"]
        assert published["/odom"] == ["nav_msgs/msg/Odometry"]
        planner.destroy_node()
        estimator.destroy_node()

"""The `irf_planner` node: thin ROS 2 wiring around the IRF planner core."""

from __future__ import annotations

import sys

from rclpy.node import Node

from irf_gait_ros.config import load_config
from irf_gait_ros.node_main import spin_main
from irf_gait_ros.ros_params import declare_config, describe, read_config


class PlannerNode(Node):
    """Declares the planner's parameters from config/ and validates them."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_planner", **kwargs)
        declare_config(self, load_config())
        self.config = read_config(self)
        self.get_logger().info("loaded configuration:\n" + describe(self.config))


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(PlannerNode, args))


if __name__ == "__main__":
    main()

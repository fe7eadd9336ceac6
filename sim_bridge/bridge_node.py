"""The `irf_sim_bridge` node: thin ROS 2 wiring around the simulated robot."""

from __future__ import annotations

import sys

from rclpy.node import Node

from irf_gait_ros.config import load_config
from irf_gait_ros.node_main import spin_main
from irf_gait_ros.ros_params import declare_config, describe, read_config


class BridgeNode(Node):
    """Declares the bridge's parameters from config/ and validates them."""

    def __init__(self, **kwargs) -> None:
        super().__init__("irf_sim_bridge", **kwargs)
        declare_config(self, load_config())
        self.config = read_config(self)
        self.get_logger().info("loaded configuration:\n" + describe(self.config))


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(BridgeNode, args))


if __name__ == "__main__":
    main()

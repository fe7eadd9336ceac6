"""`irf_robot_stack`: the robot's own stack, estimator and planner, in one process on one executor.

The same two nodes as ``irf_state_estimator`` and ``irf_planner`` (names, topics and parameters
unchanged), composed as a ROS 2 component container would: the estimator hands each ``com_state``
to the planner in the process, as rclcpp's intra-process transport would (rclpy has none; through
DDS each cycle's message was serialized and copied into both nodes), and still publishes it for
whoever else subscribes. The estimate of a cycle reaches the planner without a second process to
be scheduled. On a real-time robot the estimator and the controller share one control thread; here
that is what keeps the 4 ms cycle when the simulator takes the machine's other core.
"""

from __future__ import annotations

import sys

from rclpy.node import Node

from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.node_main import spin_main
from irf_gait_ros.ros.planner_node import PlannerNode


def make_stack() -> list[Node]:
    estimator, planner = EstimatorNode(), PlannerNode(subscribe_com_state=False)
    estimator.listeners.append(planner.on_com_state)  # in-process, as each estimate is made
    return [estimator, planner]


def main(args: list[str] | None = None) -> None:
    sys.exit(spin_main(make_stack, args))


if __name__ == "__main__":
    main()

"""The four irf_gait_msgs messages cross DDS intact between two nodes (launch-free)."""

import math

from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from ros_fixtures import ros_context, spin_until

RELIABLE = QoSProfile(
    depth=10, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL
)


def _samples() -> dict[str, object]:
    command = TurnCommand(
        steps=6, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1, model="irf"
    )
    command.header.frame_id = "world"
    command.header.stamp.sec = 12
    state = ComState(position=Point(x=0.1, y=-0.2, z=0.8), velocity=Vector3(x=0.5, y=0.01, z=0.0))
    setpoint = GaitSetpoint(
        com=Point(x=1.0, y=2.0, z=0.8),
        com_velocity=Vector3(x=0.4, y=-0.1, z=0.0),
        zmp=Point(x=1.01, y=2.02, z=0.0),
        zmp_irf=Point(x=0.07, y=1.5, z=0.0),
        left_foot=Pose(position=Point(x=1.0, y=2.1, z=0.0), orientation=Quaternion(z=0.2, w=math.sqrt(0.96))),
        right_foot=Pose(position=Point(x=1.1, y=1.9, z=0.05)),
        support=GaitSetpoint.RIGHT,
        alpha=-0.4,
        dzmp=0.037,
    )
    status = PlannerStatus(state=PlannerStatus.REJECTED, message="radius 0.01 m is too tight", steps_done=3)
    return {"turn_command": command, "com_state": state, "gait_setpoint": setpoint, "planner_status": status}


def test_constants_match_contract() -> None:
    assert (GaitSetpoint.DOUBLE, GaitSetpoint.LEFT, GaitSetpoint.RIGHT) == (0, 1, 2)
    assert (
        PlannerStatus.IDLE,
        PlannerStatus.WALKING,
        PlannerStatus.DONE,
        PlannerStatus.REJECTED,
        PlannerStatus.FAULT,
    ) == (0, 1, 2, 3, 4)


def test_each_message_arrives_intact_over_dds() -> None:
    samples = _samples()
    with ros_context() as (context, executor):
        probe = Node("probe", context=context)
        listener = Node("listener", context=context)
        received: dict[str, object] = {}
        for topic, msg in samples.items():
            listener.create_subscription(
                type(msg), topic, lambda m, topic=topic: received.setdefault(topic, m), RELIABLE
            )
        publishers = {
            topic: probe.create_publisher(type(msg), topic, RELIABLE) for topic, msg in samples.items()
        }
        for node in (probe, listener):
            executor.add_node(node)
        for topic, msg in samples.items():
            publishers[topic].publish(msg)
        assert spin_until(executor, lambda: len(received) == len(samples), timeout_s=15.0), sorted(received)
        for topic, msg in samples.items():
            assert received[topic] == msg, topic
        probe.destroy_node()
        listener.destroy_node()

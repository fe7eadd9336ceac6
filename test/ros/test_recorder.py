"""Recording: every topic into a rosbag2 (MCAP) that reads back with rosbags, and decodes from the
schemas it embeds with the Foxglove stack's own MCAP reader."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from ros_fixtures import ros_context, spin_until
from rosbags.highlevel import AnyReader

from irf_gait_ros.ros.bag_types import typestore_with_our_messages
from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import PlannerNode
from irf_gait_ros.ros.recorder import BagRecorder
from sim_bridge.bridge_node import BridgeNode


def test_a_bag_of_the_running_nodes_reads_back_with_its_topics_types_and_counts(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with ros_context() as (context, executor):
        nodes = [BridgeNode(context=context), EstimatorNode(context=context), PlannerNode(context=context)]
        recorder = BagRecorder(bag, context=context)
        for node in (*nodes, recorder):
            executor.add_node(node)
        spin_until(executor, lambda: recorder.counts.get("/com_state", 0) >= 300, 60.0)
        for node in (recorder, *nodes):
            executor.remove_node(node)
            node.destroy_node()
    assert (bag / "metadata.yaml").is_file() and list(bag.glob("*.mcap"))
    with AnyReader([bag], default_typestore=typestore_with_our_messages()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        com_states = [
            reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == "/com_state"
        ]
    assert types["/com_state"] == "irf_gait_msgs/msg/ComState"
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/joint_commands"] == "sensor_msgs/msg/JointState"
    assert types["/foot_wrench/left"] == "geometry_msgs/msg/WrenchStamped"
    assert types["/imu"] == "sensor_msgs/msg/Imu"
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert types["/planner_status"] == "irf_gait_msgs/msg/PlannerStatus"
    assert counts["/com_state"] >= 300
    # One estimate per bridge state, and one command per estimate (lock-step), give or take the
    # few in flight when the recording stopped.
    assert abs(counts["/joint_states"] - counts["/com_state"]) <= 5
    assert abs(counts["/joint_commands"] - counts["/com_state"]) <= 5
    assert len(com_states) == counts["/com_state"]
    assert all(0.7 < m.position.z < 0.9 for m in com_states)  # the standing robot's COM height
    # The file alone is enough for Foxglove or PlotJuggler: every channel's schema (ros2msg) is in it,
    # and the Foxglove stack's own reader decodes every message with them, no typestore given.
    decoded: dict[str, int] = {}
    heights: list[float] = []
    with (bag / "bag.mcap").open("rb") as f:
        mcap = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = mcap.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for _, channel, _, message in mcap.iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == "/com_state":
                heights.append(message.position.z)
    assert decoded == {topic: n for topic, n in counts.items() if n}
    assert sum(decoded.values()) == sum(counts.values())
    assert heights == [m.position.z for m in com_states]  # the same values as rosbags reads

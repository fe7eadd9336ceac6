"""A rosbag2 recorder node: every topic of the graph, serialized as it travels, into MCAP.

``ros2 bag record`` is not available on these machines (no rosbag2 in the registry), so this node
does what it does with ``rosbags``, the pure-Python rosbag2 library: it looks at the graph every
``DISCOVERY_PERIOD_S``, subscribes raw (the CDR bytes, no deserialization) to each topic it has not
seen, and writes each message with its receive time. The message definitions go into the bag from
the typestore of Jazzy plus this package's ``irf_gait_msgs`` (from their ``.msg`` files), so
``ros2 bag info/play``, Foxglove and PlotJuggler open it.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer

from irf_gait_ros.ros.bag_types import check_new_bag_folder, typestore_with_our_messages
from irf_gait_ros.ros.common import RECORDING

DISCOVERY_PERIOD_S = 0.5
SKIPPED = ("/rosout", "/parameter_events")  # node plumbing, not the robot's data


def get_message(msgtype: str) -> type:
    """The Python class of ``pkg/msg/Name``, or of an action's topic message ``pkg/action/Name_Part``
    (what rosidl_runtime_py's get_message does; it is not in these wheels)."""
    package, kind, name = msgtype.split("/")
    module = importlib.import_module(f"{package}.{kind}")
    if kind == "action" and not hasattr(module, name):  # e.g. Walk_FeedbackMessage: Walk.Impl's
        action, part = name.rsplit("_", 1)
        return getattr(getattr(module, action).Impl, part)
    return getattr(module, name)


class BagRecorder(Node):
    """Records every topic it discovers into ``path`` (a new rosbag2 folder, MCAP storage)."""

    def __init__(self, path: Path, **kwargs) -> None:
        super().__init__("irf_bag_recorder", **kwargs)
        path = check_new_bag_folder(path)
        self.typestore = typestore_with_our_messages()
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.path = path
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        # Nodes of this process that take a topic's messages (raw) from the recorder's subscription
        # rather than a second one of their own (``tap``).
        self.taps: dict[str, list[Callable[[bytes], None]]] = {}
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DISCOVERY_PERIOD_S, self.discover, clock=self.steady)
        self.discover()

    def discover(self) -> None:
        self.on_sim_time = self.get_clock().ros_time_is_active
        for topic, types in self.get_topic_names_and_types():
            if topic in self.connections or topic in SKIPPED or not types:
                continue
            msgtype = types[0]
            try:
                message_class = get_message(msgtype)
                connection = self.writer.add_connection(topic, msgtype, typestore=self.typestore)
            except (KeyError, ValueError, AttributeError, ModuleNotFoundError) as exc:
                self.get_logger().warn(f"not recording {topic} ({msgtype}): {exc}")
                self.connections[topic] = None
                continue
            self.connections[topic] = connection
            self.counts[topic] = 0
            self.create_subscription(
                message_class, topic, lambda data, t=topic: self.on_message(t, data), RECORDING, raw=True
            )

    def tap(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """``callback`` gets each message of ``topic`` (relative name, as the graph has it without
        the leading slash) the recorder takes, raw, after it is written."""
        self.taps.setdefault("/" + topic.lstrip("/"), []).append(callback)

    def on_message(self, topic: str, data: bytes) -> None:
        self.writer.write(self.connections[topic], self._receive_time_ns(), data)
        self.counts[topic] += 1
        for callback in self.taps.get(topic, ()):
            callback(data)

    def _receive_time_ns(self) -> int:
        """The node's clock (ns): the system's, read directly (rclpy's ``Clock.now()`` costs 7 us, at
        5,000 messages a second), unless the node runs on sim time (looked at on each discovery)."""
        return self.get_clock().now().nanoseconds if self.on_sim_time else time.time_ns()

    def destroy_node(self) -> None:
        self.writer.close()
        super().destroy_node()

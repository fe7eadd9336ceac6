"""`/diagnostics` for the nodes: timing figures of a periodic loop, and statuses as messages.

Each node publishes its own ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` once a second
(several publishers on one topic, as ``diagnostic_updater`` does); a full install's
``diagnostic_aggregator`` or ``rqt_runtime_monitor`` shows them. Values are strings, as the message
wants, with their unit in the key.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile

from irf_gait_ros.ros.common import RELIABLE

DIAGNOSTICS_PERIOD_S = 1.0
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def histogram_percentile(counts: Mapping[int, int], q: float) -> int:
    """The ``q``-quantile (0..1) of whole numbers given as ``{value: count}`` (counts > 0): the
    smallest value with at least ``q`` of the count at or below it."""
    values = sorted(counts)
    cumulative = np.cumsum([counts[v] for v in values])
    return values[int(np.searchsorted(cumulative, q * cumulative[-1]))]


class TimingStats:
    """The last ``window`` durations (s) of a periodic quantity, in ms figures; with a ``target_s``,
    also how many of all of them (since the start) lay within ``tolerance_s`` of it."""

    def __init__(self, window: int = 2500, target_s: float | None = None, tolerance_s: float = 0.0) -> None:
        self.values: deque[float] = deque(maxlen=window)
        self.count = 0
        self.target_s, self.tolerance_s = target_s, tolerance_s
        self.on_target = 0
        self.max_s = 0.0  # the largest of all so far

    def add(self, seconds: float) -> None:
        self.values.append(seconds)
        self.count += 1
        self.max_s = max(self.max_s, seconds)
        if self.target_s is not None and abs(seconds - self.target_s) <= self.tolerance_s + 1e-9:
            self.on_target += 1

    def on_target_since_start(self) -> dict[str, float]:
        """``{within [%] (all): .., count (all): ..}`` over every value so far."""
        if self.target_s is None or not self.count:
            return {}
        ms = self.tolerance_s * 1e3
        return {f"within {ms:g} ms, all [%]": 100 * self.on_target / self.count, "count, all": self.count}

    def figures(self, prefix: str) -> dict[str, float]:
        """``{prefix p50 [ms]: .., p99: .., max: ..}`` over the window (empty before any value)."""
        if not self.values:
            return {}
        ms = np.asarray(self.values) * 1e3
        return {
            f"{prefix} p50 [ms]": float(np.percentile(ms, 50)),
            f"{prefix} p99 [ms]": float(np.percentile(ms, 99)),
            f"{prefix} max [ms]": float(ms.max()),
        }

    def within(self) -> float:
        """Fraction of the window within ``tolerance_s`` of ``target_s`` (nan before any value, or
        without a target)."""
        if not self.values or self.target_s is None:
            return float("nan")
        return float(np.mean(np.abs(np.asarray(self.values) - self.target_s) <= self.tolerance_s + 1e-9))


def status(
    name: str, level: bytes, message: str, values: dict[str, object], hardware_id: str = ""
) -> DiagnosticStatus:
    """One DiagnosticStatus (``level``: OK, WARN, ERROR, STALE); floats with 4 significant digits."""

    def text(v: object) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=text(v)) for k, v in values.items()],
    )


class DiagnosticsPublisher:
    """Publishes a node's statuses on ``/diagnostics``, stamped with the node's clock."""

    def __init__(self, node: Node, qos: QoSProfile = RELIABLE) -> None:
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", qos)

    def publish(self, statuses: Iterable[DiagnosticStatus]) -> None:
        msg = DiagnosticArray(status=list(statuses))
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)

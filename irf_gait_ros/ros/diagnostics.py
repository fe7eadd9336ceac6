"""`/diagnostics` for the nodes: timing figures of a periodic loop, and statuses as messages.

Each node publishes its own ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` once a second
(several publishers on one topic, as ``diagnostic_updater`` does); a full install's
``diagnostic_aggregator`` or ``rqt_runtime_monitor`` shows them. Values are strings, as the message
wants, with their unit in the key.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import QoSProfile

from irf_gait_ros.ros.common import RELIABLE

FloatArray = NDArray[np.float64]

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
    also how many of all of them (since the start) lay within ``tolerance_s`` of it.

    Kept in a preallocated ring of floats: ``add`` runs in the control cycle (a few per cycle) and
    ``figures`` once a second in the same thread, where a window of 2,500 Python floats turned into
    an array and sorted twice held the cycle up 0.4 ms per figure."""

    def __init__(self, window: int = 2500, target_s: float | None = None, tolerance_s: float = 0.0) -> None:
        self._ring = np.zeros(window)
        self._next = 0  # where the next value goes
        self.count = 0
        self.target_s, self.tolerance_s = target_s, tolerance_s
        self.on_target = 0
        self.max_s = 0.0  # the largest of all so far

    def add(self, seconds: float) -> None:
        self._ring[self._next] = seconds
        self._next = (self._next + 1) % self._ring.size
        self.count += 1
        if seconds > self.max_s:
            self.max_s = seconds
        if self.target_s is not None and abs(seconds - self.target_s) <= self.tolerance_s + 1e-9:
            self.on_target += 1

    @property
    def values(self) -> FloatArray:
        """The window's values (s), oldest first."""
        if self.count < self._ring.size:
            return self._ring[: self.count].copy()
        return np.roll(self._ring, -self._next)

    def _window(self) -> FloatArray:
        """The window's values in no set order (a view: no copy)."""
        return self._ring[: min(self.count, self._ring.size)]

    def on_target_since_start(self) -> dict[str, float]:
        """``{within [%] (all): .., count (all): ..}`` over every value so far."""
        if self.target_s is None or not self.count:
            return {}
        ms = self.tolerance_s * 1e3
        return {f"within {ms:g} ms, all [%]": 100 * self.on_target / self.count, "count, all": self.count}

    def percentiles_ms(self, *q: float) -> list[float]:
        """The window's ``q``-th percentiles (ms), in one pass (empty before any value)."""
        if not self.count:
            return []
        ordered = np.sort(self._window())  # one sort: np.percentile costs 4x that for two figures
        out = []
        for quantile in q:  # numpy's default ("linear") percentile
            at = quantile / 100.0 * (ordered.size - 1)
            low = min(int(at), ordered.size - 1)
            high = min(low + 1, ordered.size - 1)
            out.append(float(ordered[low] + (at - low) * (ordered[high] - ordered[low])) * 1e3)
        return out

    def figures(self, prefix: str) -> dict[str, float]:
        """``{prefix p50 [ms]: .., p99: .., max: ..}`` over the window (empty before any value)."""
        if not self.count:
            return {}
        p50, p99 = self.percentiles_ms(50, 99)
        return {
            f"{prefix} p50 [ms]": p50,
            f"{prefix} p99 [ms]": p99,
            f"{prefix} max [ms]": float(self._window().max()) * 1e3,
        }

    def within(self) -> float:
        """Fraction of the window within ``tolerance_s`` of ``target_s`` (nan before any value, or
        without a target)."""
        if not self.count or self.target_s is None:
            return float("nan")
        return float(np.mean(np.abs(self._window() - self.target_s) <= self.tolerance_s + 1e-9))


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

"""The nodes' timing figures (``ros/diagnostics.py``): the window, its percentiles, its share on time."""

from __future__ import annotations

import numpy as np
import pytest

from irf_gait_ros.ros.diagnostics import TimingStats


@pytest.mark.parametrize("count", [1, 2, 7, 100, 100 + 37, 250])
def test_the_figures_are_numpys_percentiles_of_the_last_window_of_values(count: int) -> None:
    rng = np.random.default_rng(count)
    values = rng.exponential(0.002, count)
    stats = TimingStats(window=100, target_s=0.002, tolerance_s=0.0005)
    for v in values:
        stats.add(float(v))
    window = values[-100:]
    np.testing.assert_allclose(stats.values, window)  # oldest first
    figures = stats.figures("cycle")
    np.testing.assert_allclose(figures["cycle p50 [ms]"], 1e3 * np.percentile(window, 50))
    np.testing.assert_allclose(figures["cycle p99 [ms]"], 1e3 * np.percentile(window, 99))
    assert figures["cycle max [ms]"] == pytest.approx(1e3 * window.max())
    np.testing.assert_allclose(stats.percentiles_ms(0, 100), 1e3 * np.percentile(window, [0, 100]))
    assert stats.within() == pytest.approx(np.mean(np.abs(window - 0.002) <= 0.0005 + 1e-9))
    # Since the start, not over the window: the count, the share on time and the largest value.
    assert stats.count == count
    assert stats.max_s == pytest.approx(values.max())
    on_time = stats.on_target_since_start()
    assert on_time["count, all"] == count
    assert on_time["within 0.5 ms, all [%]"] == pytest.approx(
        100 * np.mean(np.abs(values - 0.002) <= 0.0005 + 1e-9)
    )


def test_no_value_gives_no_figure() -> None:
    stats = TimingStats(window=10)
    assert stats.figures("cycle") == {}
    assert stats.percentiles_ms(50) == []
    assert np.isnan(stats.within())
    assert stats.values.size == 0

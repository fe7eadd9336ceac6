"""Contact from the F/T normal force: hysteresis, and the weights of the handover."""

import pytest

from irf_gait_ros.errors import ConfigError
from irf_gait_ros.estimation.contact import ContactDetector


def test_hysteresis_and_weights() -> None:
    contacts = ContactDetector(on_n=60.0, off_n=30.0)
    assert contacts.update({"left": 250.0, "right": 250.0}) == {"left": 0.5, "right": 0.5}
    # Unloading: still in contact above the off threshold, weighted by its force.
    weights = contacts.update({"left": 460.0, "right": 40.0})
    assert weights["right"] == pytest.approx(40.0 / 500.0)
    assert contacts.update({"left": 490.0, "right": 20.0}) == {"left": 1.0, "right": 0.0}
    # Touching down again: out until it carries more than the on threshold.
    assert contacts.update({"left": 450.0, "right": 50.0})["right"] == 0.0
    assert contacts.update({"left": 400.0, "right": 100.0})["right"] == pytest.approx(0.2)


def test_thresholds_must_make_a_band() -> None:
    with pytest.raises(ConfigError, match="off < on"):
        ContactDetector(on_n=30.0, off_n=60.0)

"""Contact-aware feet: each sole's height follows its measured load against its commanded share."""

import dataclasses

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.foot_force import FootForceControl

CONFIG = load_config()
SOLES = {"left": (np.array([0.0, 0.075, 0.0]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}
WEIGHT_N = CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2


def _control(**control) -> FootForceControl:
    return FootForceControl(
        dataclasses.replace(CONFIG, control=dataclasses.replace(CONFIG.control, **control))
    )


def _forces_on(
    floor_m: dict[str, float], offsets_m: dict[str, float], stiffness_n_per_m: float
) -> dict[str, float]:
    """A toy of the robot on two springs: the body sinks until the feet's penetrations of their
    floors (``floor_m``, + up, under soles commanded ``offsets_m`` from the plan's) carry its weight."""

    def carried(drop: float) -> dict[str, float]:
        return {s: stiffness_n_per_m * max(0.0, floor_m[s] - (offsets_m[s] - drop)) for s in SOLES}

    low, high = -0.1, 0.1
    for _ in range(60):  # bisection on the body's drop
        mid = 0.5 * (low + high)
        low, high = (mid, high) if sum(carried(mid).values()) < WEIGHT_N else (low, mid)
    return carried(high)


def test_the_stance_foot_never_moves_and_an_early_loaded_swing_foot_is_lifted() -> None:
    control = _control(foot_force_admittance_m_per_ns=3e-4)
    single = {"left": 1.0, "right": 0.0}
    for _ in range(10):  # the swing foot (right) touches the floor early with 80 N
        offsets = control.update(single, {"left": WEIGHT_N - 80.0, "right": 80.0})
    assert offsets["left"] == 0.0
    assert offsets["right"] > 0.0  # lifted off the load the plan does not give it yet
    moved = control.soles(SOLES)
    assert moved["left"][0][2] == 0.0 and moved["right"][0][2] == pytest.approx(offsets["right"])
    assert SOLES["right"][0][2] == 0.0  # the plan's targets are not written to


def test_nothing_moves_while_the_loads_are_the_commanded_ones() -> None:
    control = _control(foot_force_admittance_m_per_ns=3e-4)
    for shares in ({"left": 1.0, "right": 0.0}, {"left": 0.3, "right": 0.7}, {"left": 0.5, "right": 0.5}):
        forces = {side: share * WEIGHT_N for side, share in shares.items()}
        assert control.update(shares, forces) == {"left": 0.0, "right": 0.0}
    assert control.soles(SOLES) is SOLES


def test_a_landing_foot_short_of_its_floor_is_lowered_until_it_carries_load() -> None:
    """A floor 1 cm lower under the left foot than the plan has it: in double support, with the
    control, the left foot comes down to the floor and takes weight; without, it carries none."""
    floor = {"left": -0.01, "right": 0.0}
    stiffness = 2e5  # N/m: 2.8 mm of sinking under the whole weight
    shares = {"left": 0.5, "right": 0.5}
    for admittance, carries in ((0.0, False), (3e-4, True)):
        control = _control(foot_force_admittance_m_per_ns=admittance, foot_force_leak_s=1.0)
        for _ in range(100):  # 0.4 s of double support
            forces = _forces_on(floor, control.offsets_m, stiffness)
            control.update(shares, forces)
        forces = _forces_on(floor, control.offsets_m, stiffness)
        assert (forces["left"] > 0.2 * WEIGHT_N) == carries, forces
    assert control.offsets_m["left"] < 0.0 < control.offsets_m["right"]  # the left down, the right up
    assert control.offsets_m["left"] - control.offsets_m["right"] < -0.005


def test_the_trailing_foot_is_unloaded_before_its_lift_off() -> None:
    """At the end of double support the commanded share of the trailing (left) foot goes to 0: its
    height rises and its load follows, a first-order lag behind (without the control this toy's
    feet share the weight evenly to the end)."""
    stiffness = 2e5
    control = _control(foot_force_admittance_m_per_ns=3e-4, foot_force_leak_s=1.0)
    left = []
    for k in range(30):
        share = max(0.0, 0.5 * (1.0 - k / 20))
        shares = {"left": share, "right": 1.0 - share}
        forces = _forces_on({"left": 0.0, "right": 0.0}, control.offsets_m, stiffness)
        left.append(forces["left"])
        control.update(shares, forces)
    assert left[-1] < 0.1 * WEIGHT_N < 0.4 * WEIGHT_N < left[0]


def test_the_offsets_leak_back_and_are_bounded() -> None:
    control = _control(
        foot_force_admittance_m_per_ns=0.05, foot_force_max_offset_m=0.01, foot_force_leak_s=0.1
    )
    control.update({"left": 0.0, "right": 1.0}, {"left": WEIGHT_N, "right": 0.0})
    assert control.offsets_m["left"] == pytest.approx(0.01)  # would be 0.05 * 0.004 * 490 ~ 0.1 m
    agreed = {"left": 0.0, "right": WEIGHT_N}
    for _ in range(25):  # 0.1 s: the leak's time constant
        control.update({"left": 0.0, "right": 1.0}, agreed)
    assert control.offsets_m["left"] == pytest.approx(0.01 * np.exp(-1.0), rel=1e-6)
    control.reset()
    assert control.offsets_m == {"left": 0.0, "right": 0.0}

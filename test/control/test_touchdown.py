"""Touch-downs on contact (control/touchdown.py): a swing sole loaded before its landing ends its
swing where it is, its foothold moved there and the walk's timeline moved on to the double support;
the planner's timeline moves on without its state (``TurningWalkPlanner.skip``)."""

import dataclasses
import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.touchdown import TouchdownTiming
from irf_gait_ros.planning.footsteps import SUPPORT_DOUBLE
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

BASE = load_config()
CONFIG = dataclasses.replace(BASE, control=dataclasses.replace(BASE.control, step_adjustment=True))


def _before_landing(left_s: float, swing_number: int = 3, **gait) -> tuple[TurningWalkPlanner, object]:
    walk = {"steps": 8, "radius_m": 0.67, "step_duration_s": 0.6, "direction": "right", **gait}
    planner = TurningWalkPlanner(CONFIG, WalkRequest.from_defaults(CONFIG.gait, **walk))
    swing = planner.footsteps.swings[swing_number]
    while planner.t < swing.t_end - left_s - 1e-9:
        planner.cycle()
    return planner, swing


def _loads(swing, swing_n: float) -> dict[str, float]:
    stance = "right" if swing.side == "left" else "left"
    return {swing.side: swing_n, stance: 480.0}


@pytest.mark.parametrize(("radius", "direction"), [(0.67, "right"), (1.06, "left"), (math.inf, "left")])
@pytest.mark.parametrize("left_s", [0.06, 0.1])
def test_an_early_contact_ends_the_swing_where_the_foot_is(radius, direction, left_s):
    planner, swing = _before_landing(left_s, radius_m=radius, direction=direction)
    state = planner.impl.state_irf.copy()
    soles = planner.soles_at(planner.k)
    # The sole commanded this cycle, a few centimetres short of its foothold and inward.
    f = planner.footsteps.footholds[swing.to_index]
    centre, yaw = soles[swing.side]
    path = planner.footsteps.path
    short = path.to_world(f.x_irf + 0.01, f.y_irf - 0.03)
    soles[swing.side] = (np.array([short[0], short[1], centre[2]]), yaw)
    timing = TouchdownTiming(CONFIG)
    landed = timing.update(planner, _loads(swing, 150.0), soles)
    assert landed is not None and landed.side == swing.side and landed.index == swing.to_index
    # The timeline is at the landing's double support, the skipped periods the time that was left.
    assert planner.footsteps.support[planner.k] == SUPPORT_DOUBLE
    assert planner.footsteps.support[planner.k - 1] != SUPPORT_DOUBLE
    assert landed.skipped == pytest.approx(left_s / planner.dt, abs=1.0)
    assert np.array_equal(planner.impl.state_irf, state)  # the state stands where it is
    # The foothold is where the foot is, and the foot's plan stands there from now on.
    assert landed.moved_irf == pytest.approx([0.01, -0.03], abs=1e-6)
    assert planner.soles_at(planner.k)[swing.side][0][:2] == pytest.approx(short, abs=1e-6)
    assert timing.landings == 1 and timing.skipped == landed.skipped
    planner.cycle()  # the MPC plans on from the double support on the moved foothold
    assert planner.fallbacks == 0


def test_a_landing_the_plan_cannot_go_on_from_leaves_the_swing_on_the_clock():
    """0.14 s early, 3 cm short and 1 cm inward on the r 0.67 m turn: from the landing the MPC
    has no solution (the plan's DCM is behind what the boxes hold), so nothing is moved."""
    planner, swing = _before_landing(0.14)
    k, soles = planner.k, planner.soles_at(planner.k)
    f = planner.footsteps.footholds[swing.to_index]
    centre, yaw = soles[swing.side]
    short = planner.footsteps.path.to_world(f.x_irf + 0.01, f.y_irf - 0.03)
    soles[swing.side] = (np.array([short[0], short[1], centre[2]]), yaw)
    timing = TouchdownTiming(CONFIG)
    assert timing.update(planner, _loads(swing, 150.0), soles) is None
    assert planner.k == k and not planner.impl.shifts.moved and timing.landings == 0
    planner.cycle()
    assert planner.fallbacks == 0


def test_no_early_contact_no_change():
    planner, swing = _before_landing(0.1)
    k, soles = planner.k, planner.soles_at(planner.k)
    timing = TouchdownTiming(CONFIG)
    assert timing.enabled and not TouchdownTiming(BASE).enabled  # with step adjustment only
    assert timing.update(planner, _loads(swing, 60.0), soles) is None  # brushing the floor
    early, _ = _before_landing(0.2)
    assert timing.update(early, _loads(swing, 400.0), early.soles_at(early.k)) is None  # too early
    late, _ = _before_landing(0.024)  # the unpushed walk's own early contact: ended on the clock
    assert timing.update(late, _loads(swing, 400.0), late.soles_at(late.k)) is None
    assert planner.k == k and not planner.impl.shifts.moved and timing.landings == 0
    # Nor a walk's last two footholds, on which its standstill is built.
    last, swing = _before_landing(0.05, swing_number=7)
    assert swing.to_index >= len(last.footsteps.footholds) - 2
    assert timing.update(last, _loads(swing, 400.0), last.soles_at(last.k)) is None


def test_the_timeline_moves_on_without_the_state_and_not_past_the_walks_end():
    planner, _ = _before_landing(0.3)
    k, state = planner.k, planner.impl.state_irf.copy()
    assert planner.skip(10) == 10 and planner.k == k + 10
    assert np.array_equal(planner.impl.state_irf, state)
    left = planner.footsteps.samples - 1 - planner.k
    assert planner.skip(left + 50) == left and planner.done

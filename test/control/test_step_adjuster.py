"""Step adjustment (control/step_adjuster.py): the DCM error grown to touch-down beyond the
deadband is stepped out, within the leg's reach and off the stance foot; the plan follows the robot
by the part it stepped once the foot is down; the error is observed through its own dynamics."""

import dataclasses
import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.step_adjuster import FeetReading, StepAdjuster
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

BASE = load_config()
CONFIG = dataclasses.replace(BASE, control=dataclasses.replace(BASE.control, step_adjustment=True))
OMEGA = CONFIG.robot.omega


def _mid_swing(swing_number: int = 3, phase: float = 0.3, **gait) -> TurningWalkPlanner:
    walk = {"steps": 8, "radius_m": 0.67, "step_duration_s": 0.6, "direction": "right", **gait}
    in_place = walk.pop("turn_in_place_rad", 0.0)
    request = dataclasses.replace(WalkRequest.from_defaults(CONFIG.gait, **walk), turn_in_place_rad=in_place)
    planner = TurningWalkPlanner(CONFIG, request)
    swing = planner.footsteps.swings[swing_number]
    while planner.t < swing.t_start + phase * (swing.t_end - swing.t_start):
        planner.cycle()
    return planner


def _irf_axes(heading: float) -> tuple[np.ndarray, np.ndarray]:
    """World directions of the IRF's x (right of the walk) and y (along it) at ``heading``."""
    return np.array([math.sin(heading), -math.cos(heading)]), np.array([math.cos(heading), math.sin(heading)])


def _decide(
    planner: TurningWalkPlanner,
    dcm_error_irf,
    adjuster: StepAdjuster | None = None,
    cycles: int = 1,
    feet: FeetReading | None = None,
):
    """Give the adjuster a measured COM off the plan's by ``dcm_error_irf`` (through its velocity)."""
    adjuster = adjuster or StepAdjuster(CONFIG)
    decision = None
    for _ in range(cycles):
        com, vel = planner.com_world()
        heading = planner.heading()
        right, along = _irf_axes(heading)
        error = dcm_error_irf[0] * right + dcm_error_irf[1] * along
        decision = adjuster.update(planner, (com, vel + OMEGA * error), (com, vel), heading, feet)
    return decision, adjuster


@pytest.mark.parametrize(("radius", "direction"), [(0.67, "right"), (1.06, "left"), (math.inf, "left")])
def test_an_error_outward_moves_the_swing_foot_out_by_its_growth_to_touch_down(radius, direction):
    planner = _mid_swing(radius_m=radius, direction=direction)
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0  # IRF x of the swing foot's outside
    error = np.array([outward * 0.07, 0.0])
    control = CONFIG.control
    # One cycle: the DCM offset asked, redirected by no more than the rate limit allows...
    quick = dataclasses.replace(CONFIG, control=dataclasses.replace(control, step_adjust_max_rate_mps=1e3))
    remaining = swing.t_end - planner.t
    asked = math.exp(OMEGA * remaining) * 0.07 - control.step_adjust_deadband_m  # the ZMP on the plan
    decision, _ = _decide(planner, error, StepAdjuster(quick))
    assert decision is not None and decision.index == swing.to_index and decision.side == swing.side
    assert decision.offset_irf[0] * outward == pytest.approx(min(asked, control.step_adjust_max_outward_m))
    # ... which is what it is at first, with the configured rate.
    slow = _mid_swing(radius_m=radius, direction=direction)
    first, _ = _decide(slow, error)
    rate_step = control.step_adjust_max_rate_mps * CONFIG.mpc.control_period_s
    assert first.offset_irf[0] * outward == pytest.approx(min(asked, rate_step))
    assert abs(decision.offset_irf[1]) < 1e-12
    # Where the foot is sent: the moved foothold of the plan's soles.
    f = planner.footsteps.footholds[swing.to_index]
    k = planner.footsteps.index(swing.t_end) + 5
    assert np.allclose(planner.soles_at(k)[swing.side][0][:2], decision.position)
    assert np.hypot(*(decision.position - (f.x, f.y))) == pytest.approx(
        np.hypot(*decision.offset_irf), abs=2e-3
    )


def test_an_error_within_the_deadband_at_touch_down_moves_nothing():
    planner = _mid_swing()
    before = planner.com_world()
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    growth = math.exp(OMEGA * (swing.t_end - planner.t))
    decision, _ = _decide(planner, np.array([0.8, -0.8]) * CONFIG.control.step_adjust_deadband_m / growth)
    assert decision is not None and not decision.offset_irf.any()
    assert not planner.impl.shifts
    assert all(np.array_equal(a, b) for a, b in zip(planner.com_world(), before, strict=True))


def test_the_plan_follows_the_robot_by_what_is_stepped_once_the_foot_is_down():
    """While the foot swings the plan is the plan; at the first cycle of the double support after
    it, its DCM moves toward the measured one by the foothold's offset (the error the step took)
    times the foothold's Eq 14 weight (what its moved boxes hold), the rest left to the
    stabilizer."""
    planner = _mid_swing()
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0
    adjuster = StepAdjuster(CONFIG)
    before = planner.com_world()
    decision, _ = _decide(planner, np.array([outward * 0.06, 0.0]), adjuster)
    assert decision.offset_irf[0] * outward > 0.0  # the rate limit: a first part of the move
    assert all(np.array_equal(a, b) for a, b in zip(planner.com_world(), before, strict=True))
    while planner.t < swing.t_end + 0.01:
        planner.cycle()
    com, vel = planner.com_world()
    # As far as the moved boxes hold it: the foothold's Eq 14 weight from the double support on.
    weight = planner.impl.shifts.anticipation(decision.index, planner.k, OMEGA)
    assert 0.5 < weight < 1.0
    assert _decide(planner, np.array([outward * 0.06, 0.0]), adjuster)[0] is None
    moved_com, moved_vel = planner.com_world()
    right, _ = _irf_axes(planner.heading())
    stepped = float((moved_com - com + (moved_vel - vel) / OMEGA) @ right)
    assert stepped == pytest.approx(weight * decision.offset_irf[0], abs=1e-3)  # the heading turned a little
    assert 0.0 < stepped * outward < 0.06


def test_a_swing_foot_down_early_holds_its_foothold():
    planner = _mid_swing()
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0
    adjuster = StepAdjuster(CONFIG)
    first, _ = _decide(planner, np.array([outward * 0.1, 0.0]), adjuster)
    other = "left" if swing.side == "right" else "right"
    down = FeetReading(None, np.zeros(2), {swing.side: 120.0, other: 380.0})
    held, _ = _decide(planner, np.array([outward * 0.2, 0.1]), adjuster, feet=down)
    assert np.array_equal(held.offset_irf, first.offset_irf)


def test_what_the_ankles_hold_is_not_stepped():
    """With the stabilizer's ZMP off the plan's by the DCM error, Eq 5 keeps the error where it
    is to touch-down: the step takes only what exceeds the deadband, however long the swing."""
    planner = _mid_swing()
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0
    right, _ = _irf_axes(planner.heading())
    quick = dataclasses.replace(
        CONFIG, control=dataclasses.replace(CONFIG.control, step_adjust_max_rate_mps=1e3)
    )
    error = 0.08
    feet = FeetReading(None, outward * error * right, None)
    decision, _ = _decide(planner, np.array([outward * error, 0.0]), StepAdjuster(quick), feet=feet)
    assert decision.offset_irf[0] * outward == pytest.approx(error - CONFIG.control.step_adjust_deadband_m)


def test_a_one_cycle_jump_of_the_estimate_moves_the_observed_error_by_its_gain():
    """The estimate's DCM jumps for a cycle where a foot lands or rolls; the DCM cannot, with the ZMP
    where the sensors put it: the observed error moves by the observer's gain of the jump."""
    planner = _mid_swing()
    adjuster = StepAdjuster(CONFIG)
    _decide(planner, np.zeros(2), adjuster)
    _decide(planner, np.array([0.2, 0.0]), adjuster)
    right, _ = _irf_axes(planner.heading())
    assert float(adjuster.dcm_error_world @ right) == pytest.approx(adjuster.dcm_gain * 0.2, rel=1e-9)
    assert 0.1 < adjuster.dcm_gain < 0.2  # 25 ms at 4 ms a cycle


def test_inward_the_foot_stays_off_the_stance_foot_and_along_the_walk_within_reach():
    planner = _mid_swing()
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0
    adjuster = StepAdjuster(CONFIG)
    decision, _ = _decide(planner, np.array([-outward * 0.5, -0.5]), adjuster, cycles=200)
    inward = adjuster.inward_limit_m(planner, swing)
    assert 0.0 <= inward < 0.01  # 0.15 m between the soles' centres, 0.14 m wide, 5 mm clearance
    assert decision.offset_irf[0] * outward == pytest.approx(-inward)
    assert decision.offset_irf[1] == pytest.approx(-CONFIG.control.step_adjust_max_backward_m)
    assert decision.limited


def test_the_foothold_holds_in_the_swings_last_moments_and_waits_for_single_support():
    planner = _mid_swing(phase=0.3)
    swing = next(sw for sw in planner.footsteps.swings if sw.t_start < planner.t < sw.t_end)
    outward = -1.0 if swing.side == "left" else 1.0
    adjuster = StepAdjuster(CONFIG)
    first, _ = _decide(planner, np.array([outward * 0.08, 0.0]), adjuster)
    while swing.t_end - planner.t > CONFIG.control.step_adjust_freeze_s / 2:
        planner.cycle()
    held, _ = _decide(planner, np.array([outward * 0.3, 0.3]), adjuster)
    assert np.array_equal(held.offset_irf, first.offset_irf)
    while planner.t < swing.t_end + 0.02:  # double support: nothing to move
        planner.cycle()
    assert _decide(planner, np.array([outward * 0.3, 0.0]), adjuster)[0] is None


def test_off_or_turning_in_place_or_closing_the_walk_it_moves_nothing():
    planner = _mid_swing()
    off = StepAdjuster(BASE)
    assert not BASE.control.step_adjustment  # off by default until it buys margin (docs/results.md)
    assert _decide(planner, np.array([0.3, 0.3]), off)[0] is None and not planner.impl.shifts
    closing = _mid_swing(swing_number=7)
    assert _decide(closing, np.array([0.3, 0.3]))[0] is None and not closing.impl.shifts
    in_place = _mid_swing(radius_m=math.inf, turn_in_place_rad=0.2)
    assert in_place.footsteps.request.in_place
    assert _decide(in_place, np.array([0.3, 0.3]))[0] is None and not in_place.impl.shifts


@pytest.mark.parametrize("phase", [0.55, 0.7])
def test_a_move_the_plan_cannot_hold_moves_the_plans_dcm_by_its_eq14_weight(phase):
    """Late in a swing a foothold moved along the path to the limit leaves the plan's DCM where the
    unmoved walk has it, and the stability constraint then asks what no ZMP in the moved boxes
    gives: left so, every forward QP fails (the planner runs on its last solution). After the
    first failure the adjuster moves the plan's DCM by Eq 14's weight of the move, and the QPs
    have solutions again. (Across the path the planner moves the DCM itself: ``recaptured``.)"""
    axis = 1
    control = dataclasses.replace(CONFIG.control, step_adjust_max_rate_mps=1e3)
    quick = dataclasses.replace(CONFIG, control=control)
    planners = [_mid_swing(phase=phase) for _ in range(2)]
    swing = next(sw for sw in planners[0].footsteps.swings if sw.t_start < planners[0].t < sw.t_end)
    error = np.zeros(2)
    error[axis] = 0.3 * ((-1.0 if swing.side == "left" else 1.0) if axis == 0 else 1.0)
    adjuster = StepAdjuster(quick)
    held, _ = _decide(planners[0], error, adjuster)
    assert abs(held.offset_irf[axis]) > 0.15 and held.limited
    planners[1].impl.shifts.move(swing.to_index, held.offset_irf, planners[1].t)  # the move alone
    for planner in planners:
        planner.cycle()
        assert planner.fallbacks == 1
    planner = planners[0]
    (com, vel), k = planner.com_world(), planner.k
    weight = planner.impl.shifts.anticipation(swing.to_index, k, OMEGA)
    assert 0.0 < weight < 1.0
    _decide(planner, error, adjuster)
    moved_com, moved_vel = planner.com_world()
    right, along = _irf_axes(planner.heading())
    moved = moved_com - com + (moved_vel - vel) / OMEGA
    assert float(moved @ (right, along)[axis]) == pytest.approx(weight * held.offset_irf[axis], rel=0.02)
    for plan in planners:
        for _ in range(25):
            plan.cycle()
    assert planners[0].fallbacks == 1  # held
    assert planners[1].fallbacks == 26  # not held: no QP solved since the move

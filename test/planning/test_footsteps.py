"""Footsteps on arcs (Eqs 19-20), swing feet, standstill ends, mirror symmetry, AZR containment."""

import itertools
import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.azr import (
    box_boundary,
    convex_polygon,
    fit_irf_box,
    fit_irf_boxes,
    foot_rectangle,
    halfplanes,
    signed_distance_inside,
)
from irf_gait_ros.planning.footsteps import MAX_TURN_PER_STEP_RAD, SUPPORT_DOUBLE, plan_footsteps
from irf_gait_ros.planning.request import WalkRequest

CONFIG = load_config()
W = CONFIG.robot.hip_width_m


def _plan(**gait):
    return plan_footsteps(WalkRequest.from_defaults(CONFIG.gait, **{"steps": 8, **gait}), CONFIG)


@pytest.mark.parametrize(("radius", "direction"), [(0.67, "right"), (1.06, "left")])
def test_radii_arcs_and_yaw_steps(radius: float, direction: str) -> None:
    plan = _plan(radius_m=radius, direction=direction)
    sign = -1.0 if direction == "right" else 1.0
    centre = np.array([0.0, sign * radius])
    theta = CONFIG.gait.step_length_m / radius
    inner_side = direction
    for f in plan.footholds:
        r = np.linalg.norm(np.array([f.x, f.y]) - centre)
        expected = radius - W / 2 if f.side == inner_side else radius + W / 2  # Eq 20: r and r + w_hip
        assert r == pytest.approx(expected, abs=1e-12)
    walking = plan.footholds[2:-1]  # the last step closes the feet
    yaws = np.array([f.yaw for f in walking])
    assert np.allclose(np.diff(yaws), sign * theta, atol=1e-12)  # yaw increment D / r_c per step
    for side in ("left", "right"):
        same = [f for f in plan.footholds[:-1] if f.side == side]
        r_foot = radius - W / 2 if side == inner_side else radius + W / 2
        for a, b in itertools.pairwise(same[1:]):
            chord = np.hypot(b.x - a.x, b.y - a.y)
            arc = 2 * r_foot * math.asin(chord / (2 * r_foot))
            assert arc == pytest.approx(2 * theta * r_foot, abs=1e-9)  # Eq 19: l = theta r per foot


def test_swing_foot_starts_and_ends_at_rest_on_its_arc() -> None:
    plan = _plan(radius_m=0.67)
    eps = 1e-4
    for swing in plan.swings[1:]:
        a, b = plan.footholds[swing.from_index], plan.footholds[swing.to_index]
        start, _ = plan.foot_state(swing.side, swing.t_start + eps)
        end, _ = plan.foot_state(swing.side, swing.t_end - eps)
        # Clamped cubic: displacement ~ v' eps^2, so the speed at lift-off/touch-down is ~0.
        assert np.linalg.norm(start[:2] - [a.x, a.y]) < 1e-5
        assert np.linalg.norm(end[:2] - [b.x, b.y]) < 1e-5
        mid, yaw = plan.foot_state(swing.side, 0.5 * (swing.t_start + swing.t_end))
        assert mid[2] == pytest.approx(CONFIG.gait.swing_height_m, abs=1e-9)
        r_foot = np.linalg.norm(mid[:2] - [0.0, -0.67])
        assert r_foot == pytest.approx(np.linalg.norm([a.x, a.y + 0.67]), abs=1e-9)  # follows its arc
        assert min(a.yaw, b.yaw) - 1e-12 <= yaw <= max(a.yaw, b.yaw) + 1e-12


def test_starts_and_ends_standing_in_double_support_side_by_side() -> None:
    plan = _plan(radius_m=0.67)
    first, second, last, partner = (
        plan.footholds[0],
        plan.footholds[1],
        plan.footholds[-1],
        plan.footholds[-2],
    )
    assert first.y_irf == second.y_irf == 0.0
    assert last.y_irf == partner.y_irf and last.side != partner.side
    assert plan.support[0] == SUPPORT_DOUBLE
    assert plan.support[plan.samples - 1] == SUPPORT_DOUBLE
    assert np.all(plan.vel_ref[plan.samples :, 1] == 0.0)


def test_straight_walk_is_the_large_radius_limit() -> None:
    straight = _plan(radius_m=math.inf)
    huge = _plan(radius_m=1e7)
    for a, b in zip(straight.footholds, huge.footholds, strict=True):
        assert abs(a.x - b.x) < 1e-6 and abs(a.y - b.y) < 1e-6 and abs(a.yaw - b.yaw) < 1e-6
    assert np.max(np.abs(straight.zmp_lo - huge.zmp_lo)) < 1e-5


def test_left_and_right_turns_are_mirror_images() -> None:
    right, left = _plan(radius_m=0.67, direction="right"), _plan(radius_m=0.67, direction="left")
    for r, m in zip(right.footholds, left.footholds, strict=True):
        assert r.side != m.side
        assert (r.x, -r.y, -r.yaw) == pytest.approx((m.x, m.y, m.yaw), abs=1e-12)
    assert np.allclose(right.zmp_lo[:, 0], -left.zmp_hi[:, 0], atol=1e-9)


def test_azr_box_lies_inside_the_support_polygon_with_margin() -> None:
    plan = _plan(radius_m=0.67)
    margin = CONFIG.mpc.zmp_margin_m
    for i in range(0, plan.samples, 5):
        t = i * plan.dt
        A, b = halfplanes(plan.support_polygon(t))
        edge = plan.path.to_world(*box_boundary(plan.zmp_lo[i], plan.zmp_hi[i]).T)
        assert np.min(signed_distance_inside(A, b, edge)) >= margin - 1e-6, t


def test_a_turn_too_tight_for_the_feet_is_rejected_with_the_minimum() -> None:
    with pytest.raises(InvalidRequestError, match=r"too tight for the feet.*needs > 0\.\d+ m"):
        _plan(radius_m=0.12)


@pytest.mark.parametrize("radius", [0.3, 0.4])
def test_a_turn_tighter_than_the_hip_yaw_allows_is_walked_with_shorter_steps(radius: float) -> None:
    plan = _plan(radius_m=radius, step_length_m=0.33)
    used = plan.request.step_length_m
    assert used < 0.33 and used == pytest.approx(MAX_TURN_PER_STEP_RAD * radius, abs=1e-3)
    yaws = [f.yaw for f in plan.footholds if f.side == "left"]
    assert np.max(np.abs(np.diff(yaws))) <= 2 * MAX_TURN_PER_STEP_RAD + 1e-9  # one foot: two steps
    assert _plan(radius_m=0.67, step_length_m=0.33).request.step_length_m == 0.33  # not shortened


@pytest.mark.parametrize("step_time", [0.592, 0.476, 0.396])
def test_step_times_off_the_double_support_grid_plan(step_time: float) -> None:
    # 20 % double support of these is not a multiple of 4 ms: snapped, it must not read as a pause.
    plan = _plan(step_duration_s=step_time)
    assert len(plan.swings) == plan.request.steps


def test_boxes_fitted_in_one_batch_are_the_boxes_fitted_one_by_one() -> None:
    """The double supports' boxes are fitted in batches (``fit_irf_boxes``); each is the box
    ``fit_irf_box`` fits alone, and keeps the margin in the world."""
    plan = _plan(radius_m=0.5)
    margin = CONFIG.mpc.zmp_margin_m
    left, right = (f for f in plan.footholds[2:4])
    corners = [
        foot_rectangle((f.x, f.y), f.yaw, CONFIG.robot.foot_length_m, CONFIG.robot.foot_width_m)
        for f in (left, right)
    ]
    polygon = halfplanes(convex_polygon(np.concatenate(corners)))
    centre = np.array([0.5 * (left.x_irf + right.x_irf), 0.5 * (left.y_irf + right.y_irf)])
    rng = np.random.default_rng(3)
    lo = centre - 0.06 + rng.uniform(-0.02, 0.02, (40, 2))
    hi = centre + 0.06 + rng.uniform(-0.02, 0.02, (40, 2))
    batch_lo, batch_hi = fit_irf_boxes(plan.path, lo, hi, polygon, margin)
    for i in range(lo.shape[0]):
        one_lo, one_hi = fit_irf_box(plan.path, lo[i], hi[i], polygon, margin)
        assert np.allclose(batch_lo[i], one_lo, atol=1e-12) and np.allclose(batch_hi[i], one_hi, atol=1e-12)
        edge = plan.path.to_world(*box_boundary(batch_lo[i], batch_hi[i]).T)
        assert np.min(signed_distance_inside(*polygon, edge)) >= margin - 1e-6
    with pytest.raises(InvalidRequestError, match="too small"):
        fit_irf_boxes(plan.path, lo, hi, polygon, 0.2)  # a margin wider than the feet

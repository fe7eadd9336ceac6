"""Footsteps on arcs (Eqs 19-20), swing feet, standstill ends, mirror symmetry, AZR containment."""

import itertools
import math
import pickle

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
from irf_gait_ros.planning.footsteps import (
    KEEP_MARGIN_SAMPLES,
    MAX_TURN_PER_STEP_RAD,
    SUPPORT_DOUBLE,
    FootstepPlan,
    halt_footsteps,
    plan_footsteps,
    replan_footsteps,
    rows_read_from,
    timeline_zeros,
)
from irf_gait_ros.planning.momentum import leg_momentum_shift
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.twist import Twist, twist_request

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


# ----- a change planned from the walk's present on (replan_footsteps' keep_until_s) -------------
def _twist_walk(vx: float, vy: float, wz: float, steps: int = 4) -> FootstepPlan:
    plan = plan_footsteps(twist_request(Twist(vx, vy, wz), CONFIG, steps), CONFIG)
    leg_momentum_shift(plan, CONFIG)  # as the walk in progress has them: made by its planner
    plan.foot_trajectory("left")
    return plan


def _same_from(rebuilt: FootstepPlan, kept: FootstepPlan, t_now: float) -> None:
    """``kept`` (planned from ``t_now`` on) is ``rebuilt`` (planned whole) wherever the walk reads."""
    first = max(round(t_now / CONFIG.mpc.control_period_s) - KEEP_MARGIN_SAMPLES, 0)
    assert kept.footholds == rebuilt.footholds and kept.swings == rebuilt.swings
    assert kept.box_keys == rebuilt.box_keys and kept.duration_s == rebuilt.duration_s
    for name in ("support", "zmp_lo", "zmp_hi", "zmp_ref", "vel_ref", "kappa_ref"):
        assert np.array_equal(getattr(kept, name)[first:], getattr(rebuilt, name)[first:]), name
    for side in ("left", "right"):
        for a, b in zip(kept._trajectories()[side], rebuilt._trajectories()[side], strict=True):
            assert np.array_equal(a[first:], b[first:]), side
    a, b = leg_momentum_shift(kept, CONFIG), leg_momentum_shift(rebuilt, CONFIG)
    assert np.array_equal(a.irf[first:], b.irf[first:]) and np.array_equal(a.world[first:], b.world[first:])


@pytest.mark.parametrize(
    ("walk", "changes"),
    [
        ((0.3, 0.0, 0.2), [(0.25, 0.0, -0.45), (0.3, 0.0, 0.0), (0.2, 0.0, 0.3)]),  # arcs both ways, straight
        ((0.3, 0.0, 0.0), [(0.1, 0.0, 0.2), (0.3, 0.0, 0.0)]),
        ((-0.15, 0.0, 0.0), [(-0.1, 0.0, 0.2), (-0.15, 0.0, -0.1)]),  # backward
        ((0.0, 0.1, 0.0), [(0.0, 0.08, 0.0), (0.0, 0.1, 0.0)]),  # sideways
        ((0.2, 0.05, -0.3), [(0.2, 0.05, 0.1)]),  # a mix
    ],
)
@pytest.mark.parametrize("t_first", [0.3, 1.05, 1.3, 1.52])  # standing, lift-off, single and double support
def test_a_change_plans_from_its_present_on_what_a_rebuild_plans(walk, changes, t_first: float) -> None:
    """A change keeps the walk's timeline before its present and recomputes only what follows (the
    boxes of the footholds it keeps, their splines and poses are the walk's own): from a few samples
    before its present on, the same plan to the bit as one rebuilt whole, for every kind of walk,
    at every phase of a step, for a chain of changes, and for a halt after them."""
    plan, t_now = _twist_walk(*walk), t_first
    for change in changes:
        request = twist_request(Twist(*change), CONFIG, 4)
        rebuilt = replan_footsteps(plan, t_now + 0.004, request)
        kept = replan_footsteps(plan, t_now + 0.004, request, keep_until_s=t_now)
        _same_from(rebuilt, kept, t_now)
        plan, t_now = kept, t_now + 0.62
    for more in (0, 1):
        _same_from(
            halt_footsteps(plan, t_now, more), halt_footsteps(plan, t_now, more, keep_until_s=t_now), t_now
        )


def test_a_change_fits_the_boxes_of_the_steps_ahead_only(monkeypatch) -> None:
    """What a change of a long walk computes does not grow with the walk's age: it fits the AZR
    boxes of its new footholds (and the double supports between them), not every foothold's since
    the start (a whole rebuild fitted them all: 233 ms a change after a minute's walk)."""
    import irf_gait_ros.planning.footsteps as footsteps

    fits = []

    def counted(path, lo, hi, polygon, margin):
        fits.append(np.reshape(lo, (-1, 2)).shape[0])
        return fit_irf_boxes(path, lo, hi, polygon, margin)

    plan, t_now = _twist_walk(0.3, 0.0, 0.2), 1.3
    counts = []
    for i in range(30):
        request = twist_request(Twist(0.3, 0.0, 0.2 if i % 2 else 0.1), CONFIG, 4)
        monkeypatch.setattr(footsteps, "fit_irf_boxes", counted)
        fits.clear()
        plan = replan_footsteps(plan, t_now + 0.004, request, keep_until_s=t_now)
        monkeypatch.undo()
        counts.append(len(fits))
        t_now += 0.6
    assert len(plan.footholds) > 30
    assert max(counts[5:]) <= max(counts[:5]), counts  # as many at the 30th change as at the first
    rebuilt = replan_footsteps(plan, t_now + 0.004, request)  # and a rebuild fits every foothold
    assert len(rebuilt._boxes) > max(counts) + 20


def test_a_plan_in_transit_carries_its_present_and_comes_back_with_zeros_before() -> None:
    """``in_transit``: the pickle of a walk carries the rows from what planning from its present
    reads on, whatever the walk's age (not the walk since its start), and unpickled it is the plan
    there, zeros before."""
    plan, t_now = _twist_walk(0.3, 0.0, 0.2), 1.3
    sizes = {}
    for i in range(40):
        request = twist_request(Twist(0.3, 0.0, 0.2 if i % 2 else 0.1), CONFIG, 4)
        plan = replan_footsteps(plan, t_now + 0.004, request, keep_until_s=t_now)
        leg_momentum_shift(plan, CONFIG)
        t_now += 0.6
        rows = rows_read_from(CONFIG, round(t_now / CONFIG.mpc.control_period_s))
        if i in (4, 39):
            sizes[i] = (len(pickle.dumps(plan)), len(pickle.dumps(plan.in_transit(rows))))
    assert sizes[39][0] > 2 * sizes[4][0]  # the walk grows...
    assert sizes[39][1] < 1.2 * sizes[4][1]  # ...what is sent does not (its footholds a little)
    back = pickle.loads(pickle.dumps(plan.in_transit(rows)))
    assert back._rows_from == rows and back.footholds == plan.footholds and back.swings == plan.swings
    for name in ("support", "zmp_lo", "zmp_hi", "zmp_ref", "vel_ref", "kappa_ref"):
        a, b = getattr(back, name), getattr(plan, name)
        assert np.array_equal(a[rows:], b[rows:]) and not np.any(a[:rows]), name
    momentum = leg_momentum_shift(back, CONFIG).irf
    assert np.array_equal(momentum[rows:], leg_momentum_shift(plan, CONFIG).irf[rows:])
    assert plan._rows_from == 0  # the plan itself is whole


@pytest.mark.parametrize("rows", [10, 100_000])
def test_timeline_zeros_are_writable_zeros_of_any_length(rows: int) -> None:
    """Short or a long walk's (mapped lazily), the same zeros: written where asked only."""
    out = timeline_zeros((rows, 2))
    assert out.shape == (rows, 2) and out.dtype == np.float64 and out.flags.writeable
    assert not out.any()
    out[rows // 2 :] = 1.5
    assert not out[: rows // 2].any() and np.all(out[rows // 2 :] == 1.5)
    assert timeline_zeros((rows,), np.int8).dtype == np.int8

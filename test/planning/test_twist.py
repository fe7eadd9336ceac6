"""Velocity commands as IRF walks (planning/twist.py, footsteps about the body): backward, sideways,
diagonal, on arcs and in place; the limits; the feet never nearer than standing; no MPC fallback."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import InvalidRequestError, RequestError
from irf_gait_ros.planning.azr import foot_rectangle, halfplanes
from irf_gait_ros.planning.footsteps import (
    MAX_TURN_PER_STEP_RAD,
    SOLE_CLEARANCE_M,
    arc_half_width_m,
    in_place_half_width_m,
    plan_footsteps,
    replan_footsteps,
    same_kind,
)
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.twist import Twist, saturate, twist_request

CONFIG = load_config()
W = CONFIG.robot.hip_width_m
T = CONFIG.gait.step_duration_s
GAP = SOLE_CLEARANCE_M  # the nearest two soles may come (1 cm standing side by side)


def _soles_gap(a, b) -> float:
    """A lower bound of the distance between two soles (their corners against the other's edges)."""
    length, width = CONFIG.robot.foot_length_m, CONFIG.robot.foot_width_m
    pa = foot_rectangle((a.x, a.y), a.yaw, length, width)
    pb = foot_rectangle((b.x, b.y), b.yaw, length, width)
    (A, ca), (B, cb) = halfplanes(pa), halfplanes(pb)
    return min(float(np.min(np.max(pb @ A.T - ca, axis=1))), float(np.min(np.max(pa @ B.T - cb, axis=1))))


def test_a_twist_is_a_path_speed_curvature_and_walk_angle() -> None:
    r = twist_request(Twist(0.2, 0.05, -0.3), CONFIG, 8)
    v = math.hypot(0.2, 0.05)
    assert r.step_length_m == pytest.approx(v * T) and r.radius_m == pytest.approx(v / 0.3)
    assert r.direction == "right" and r.walk_angle_rad == pytest.approx(math.atan2(0.05, 0.2))
    back = twist_request(Twist(-0.15, 0.0, 0.0), CONFIG, 8)
    assert math.isinf(back.radius_m) and back.walk_angle_rad == pytest.approx(math.pi)
    spin = twist_request(Twist(0.0, 0.0, -0.4), CONFIG, 8)
    assert spin.in_place and spin.turn_in_place_rad == pytest.approx(-0.4 * T) and spin.speed_mps == 0.0
    assert twist_request(Twist(0.0, 0.0, 0.0), CONFIG, 8) is None


def test_limits_saturate_and_say_so_and_garbage_is_refused() -> None:
    g = CONFIG.gait
    got, note = saturate(Twist(3.0, -1.0, 9.0), CONFIG)
    # Clipped per axis, then onto the ellipsoid through the limits (all three at theirs: 1/sqrt(3)).
    corner = np.array([g.max_forward_mps, -g.max_lateral_mps, g.max_yaw_rate_radps]) / math.sqrt(3)
    assert np.allclose([got.vx, got.vy, got.wz], corner)
    assert "vx 3 -> " in note and "vy" in note and "wz" in note and got.speed_mps > 0
    assert saturate(Twist(-9.0, 0.0, 0.0), CONFIG)[0].vx == -g.max_backward_mps
    assert saturate(Twist(0.1, 0.0, 0.0), CONFIG)[1] == ""
    # A mix is scaled onto the ellipsoid through the limits, its direction kept.
    mixed, note = saturate(Twist(-g.max_backward_mps, g.max_lateral_mps, g.max_yaw_rate_radps), CONFIG)
    reach = (mixed.vx / g.max_backward_mps) ** 2 + (mixed.vy / g.max_lateral_mps) ** 2
    assert reach + (mixed.wz / g.max_yaw_rate_radps) ** 2 == pytest.approx(1.0)
    assert mixed.vy / mixed.vx == pytest.approx(-g.max_lateral_mps / g.max_backward_mps) and note
    inside = Twist(0.5 * g.max_forward_mps, 0.5 * g.max_lateral_mps, 0.0)
    assert saturate(inside, CONFIG) == (inside, "")
    for bad in (Twist(math.nan, 0, 0), Twist(0, math.inf, 0)):
        with pytest.raises(RequestError, match="not finite"):
            saturate(bad, CONFIG)
    for text in ("1,2", "a,b,c", "1,2,3,4"):
        with pytest.raises(RequestError, match="VX,VY,WZ"):
            Twist.parse(text)
    # In place the turning foot opens two turns a step: the yaw rate limit keeps it within the hip's.
    assert 2 * g.max_yaw_rate_radps * T <= MAX_TURN_PER_STEP_RAD + 1e-9
    with pytest.raises(InvalidRequestError, match="hip yaw"):
        plan_footsteps(twist_request(Twist(0, 0, 0.7), CONFIG, 6), CONFIG)


@pytest.mark.parametrize(
    "twist",
    [(0.3, 0, 0), (-0.15, 0, 0), (-0.25, 0, 0.2), (0, 0.1, 0), (0, -0.14, 0), (0.1, -0.12, 0), (0, 0, 0.5),
     (0, 0, -0.2), (0.3, 0, 0.45), (0.2, 0.05, -0.3), (-0.1, 0.08, 0.25)],
)  # fmt: skip
def test_every_walk_keeps_its_feet_apart_and_its_mpc_solved(twist: tuple[float, float, float]) -> None:
    walk = twist_request(saturate(Twist(*twist), CONFIG)[0], CONFIG, 10)
    planner = TurningWalkPlanner(CONFIG, walk)
    fs = planner.footsteps
    # Consecutive footholds (one lifts while the other stands, and the two the robot stands on).
    for a, b in zip(fs.footholds, fs.footholds[1:], strict=False):
        if a.side != b.side:
            assert _soles_gap(a, b) >= GAP - 1e-6
    log = planner.run()
    assert not any(row.fallback for row in log.rows)
    # The body walks the twist: the feet end side by side, turned by the yaw the steps asked for.
    last, partner = fs.footholds[-1], fs.footholds[-2]
    assert last.beside(partner)
    body_turn = last.yaw
    if walk.in_place:
        # Each opening step turns the turning foot two turns, and the last step closes the feet.
        assert body_turn == pytest.approx(2 * walk.turn_in_place_rad * (walk.steps // 2), abs=1e-9)
        # At its rate from the first step: the turning foot opens two turns beyond the standing one.
        first = fs.footholds[2]
        standing = next(f for f in fs.footholds[:2] if f.side != first.side)
        assert first.yaw - standing.yaw == pytest.approx(2 * walk.turn_in_place_rad, abs=1e-9)
        assert np.hypot(last.x + partner.x, last.y + partner.y) / 2 < 1e-9  # the path is a point
    else:
        assert body_turn == pytest.approx(walk.curvature * walk.step_length_m * (walk.steps - 1), abs=1e-9)


def test_backward_and_sideways_walks_are_straight_walks_in_the_irf_with_the_feet_about_the_body() -> None:
    back = plan_footsteps(twist_request(Twist(-0.15, 0, 0), CONFIG, 6), CONFIG)
    for f in back.footholds:
        assert f.yaw == pytest.approx(0.0, abs=1e-12)  # the body faces +x, walking -x
        assert f.x_irf == pytest.approx(W / 2 if f.side == "left" else -W / 2)  # the path's right is its left
    assert back.footholds[-1].x == pytest.approx(-0.15 * T * 5)
    left = plan_footsteps(twist_request(Twist(0, 0.1, 0), CONFIG, 6), CONFIG)
    assert left.swings[0].side == "left"  # it steps out, the right closes
    separations = [abs(b.y - a.y) for a, b in zip(left.footholds, left.footholds[1:], strict=False)]
    assert min(separations) == pytest.approx(W) and max(separations) == pytest.approx(W + 2 * 0.1 * T)
    # Along the path (+y in the world): the walk's mean speed, its closing step included.
    lateral, along = left.vel_ref[left.index(2.0)]
    assert lateral == 0.0 and 0.08 < along <= 0.1


def test_the_stance_widens_only_where_turned_soles_would_meet() -> None:
    assert in_place_half_width_m(CONFIG, 0.02) == pytest.approx(W / 2)
    widths = [in_place_half_width_m(CONFIG, t) for t in (0.1, 0.2, 0.3)]
    assert widths == sorted(widths) and widths[-1] > W / 2
    # The paper's arcs (0.33 m steps, staggered by more than a sole) keep Eq 20's hip width; short
    # steps on an arc stand the soles beside each other turned, and widen.
    for radius in (0.4, 0.67, 1.06):
        assert arc_half_width_m(CONFIG, 1 / radius, 0.33) == W / 2
    assert arc_half_width_m(CONFIG, 1 / 0.67, 0.12) > W / 2
    assert arc_half_width_m(CONFIG, 0.0, 0.05) == W / 2


def test_a_turn_in_place_given_its_end_lands_there_and_changes_keep_the_kind() -> None:
    spin = twist_request(Twist(0, 0, 0.5), CONFIG, 20)
    plan = plan_footsteps(spin, CONFIG)
    t_now = plan.swings[6].t_start + 0.1
    end = 0.5 * 5.0  # the yaw its command asked for by then
    closing = replan_footsteps(plan, t_now, _replace(spin, steps=2, in_place_end_rad=end))
    last, partner = closing.footholds[-1], closing.footholds[-2]
    assert last.beside(partner) and last.yaw == pytest.approx(end, abs=1e-9)
    walk = twist_request(Twist(0.2, 0, 0), CONFIG, 8)
    assert same_kind(walk, twist_request(Twist(0.3, 0, 0.2), CONFIG, 8))
    assert not same_kind(walk, twist_request(Twist(0, 0.1, 0), CONFIG, 8))
    assert not same_kind(walk, spin)
    with pytest.raises(InvalidRequestError, match="comes to a stop"):
        replan_footsteps(plan_footsteps(walk, CONFIG), 1.5, twist_request(Twist(0, 0.1, 0), CONFIG, 8))


def _replace(request, **changes):
    import dataclasses

    return dataclasses.replace(request, **changes)


def test_a_command_ends_a_turn_in_place_before_another_kind_of_walk_and_changes_any_other():
    """``command_action``, which the planner node's cmd_vel and the offline schedules both follow."""
    from irf_gait_ros.planning.twist import CLOSE, CLOSE_THEN_WALK, WALK, command_action

    config = load_config()
    arc = twist_request(Twist(0.3, 0.0, 0.2), config, 8)
    faster = twist_request(Twist(0.4, 0.0, 0.2), config, 8)
    sideways = twist_request(Twist(0.0, 0.1, 0.0), config, 8)
    in_place = twist_request(Twist(0.0, 0.0, 0.4), config, 8)
    other_turn = twist_request(Twist(0.0, 0.0, -0.4), config, 8)
    assert command_action(None, arc) == WALK and command_action(arc, faster) == WALK
    assert command_action(arc, sideways) == WALK  # another kind: the session closes and hands over
    assert command_action(arc, None) == command_action(in_place, None) == CLOSE
    assert command_action(in_place, arc) == command_action(in_place, other_turn) == CLOSE_THEN_WALK
    assert command_action(in_place, in_place) == WALK

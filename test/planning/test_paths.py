"""Paths: waypoints smoothed into a chain of arcs, and footsteps along it (no ROS, no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.footsteps import MAX_TURN_PER_STEP_RAD, plan_footsteps
from irf_gait_ros.planning.paths import smooth_path
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

CONFIG = load_config()


def figure_eight(radius: float = 1.0, n: int = 64) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    left = np.stack([radius * np.sin(t), radius * (1 - np.cos(t))], axis=1)
    right = np.stack([radius * np.sin(t), -radius * (1 - np.cos(t))], axis=1)
    return np.vstack([left, right, [[0.0, 0.0]]])


def test_a_sampled_circle_becomes_arcs_of_its_curvature_through_its_points() -> None:
    t = np.linspace(0.0, 1.5 * np.pi, 40)
    points = np.stack([np.sin(t), 1 - np.cos(t)], axis=1)  # r 1 m, left, from the origin along +x
    path = smooth_path(points, start=(0.0, 0.0), heading=0.0)
    assert path.length_m == pytest.approx(1.5 * np.pi, rel=0.01)
    middle = path.reference.kappas[len(path.reference.kappas) // 4 : -len(path.reference.kappas) // 4]
    assert np.allclose(middle, 1.0, atol=0.05)
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(path.points(0.005)).query(points)
    assert distance.max() < 0.01


def test_figure_eight_turns_both_ways_in_one_walk_with_the_feet_along_the_heading() -> None:
    request = WalkRequest.from_defaults(CONFIG.gait, steps=10000).along(figure_eight())
    plan = plan_footsteps(request, CONFIG)
    # As long as the path: whole steps of at most 0.33 m cover it, and the last closes the feet at
    # its end.
    length = smooth_path(figure_eight(), start=(0.0, 0.0), heading=0.0).length_m
    assert plan.request.steps == math.ceil(length / 0.33) + 1
    assert plan.request.step_length_m == pytest.approx(length / (plan.request.steps - 1))
    assert plan.request.step_length_m <= 0.33
    last_two = plan.footholds[-2:]
    middle = np.mean([(f.x, f.y) for f in last_two], axis=0)
    end = plan.path.to_world(0.0, length)
    assert np.linalg.norm(middle - end) < 1e-6 and {f.side for f in last_two} == {"left", "right"}
    kappas = plan.path.kappas
    assert kappas.max() > 0.8 and kappas.min() < -0.8  # left, then right, in one walk
    assert len({sw.group for sw in plan.swings}) == 1  # no stop: one command, one reference speed
    for f in plan.footholds:
        assert f.yaw == pytest.approx(float(plan.path.heading(f.y_irf)))
    turn = np.abs(np.diff(np.unwrap([f.yaw for f in plan.footholds[2:]])))
    assert turn.max() <= MAX_TURN_PER_STEP_RAD + 1e-9
    # The planner walks it: no MPC fallback, and the ZMP always inside the support.
    planner = TurningWalkPlanner(CONFIG, plan.request, plan)
    while not planner.done:
        assert not planner.cycle().fallback


@pytest.mark.parametrize(
    ("points", "reason"),
    [
        ([(0.0, 0.0)], "at least two distinct waypoints"),
        ([(0.0, 0.0), (math.nan, 1.0)], "not finite"),
        ([(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)], "off the robot's heading"),  # leaves along +y, robot +x
        # A hairpin 0.1 m wide: tighter than the feet can turn.
        (
            [(0, 0), (0.2, 0), (0.4, 0), (0.6, 0), (0.6, 0.05), (0.6, 0.1), (0.4, 0.1), (0.2, 0.1)],
            "tightest turn",
        ),
    ],
)
def test_bad_paths_are_refused_with_a_reason(points, reason: str) -> None:
    with pytest.raises(InvalidRequestError, match=reason):
        plan_footsteps(WalkRequest.from_defaults(CONFIG.gait, steps=40).along(points), CONFIG)

"""IRF <-> world: exact round trip, straight limit, velocities, unwrapping."""

import numpy as np
import pytest

from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.irf_frame import ReferencePath

CURVATURES = [0.0, 1 / 0.67, -1 / 0.67, 1 / 1.06]


@pytest.mark.parametrize("kappa", CURVATURES)
def test_round_trip_within_1e9(kappa: float) -> None:
    path = ReferencePath.build(
        [0.0, 1.3, 2.0], [kappa, -0.5 * kappa, kappa], origin=(0.4, -1.0), heading0=0.3
    )
    y = np.linspace(-0.3, 9.0, 3001)  # beyond 2 pi of heading for the tight turns
    x = 0.12 * np.sin(5 * y)
    world = path.to_world(x, y)
    back = path.to_irf(world, y + 0.04)  # a hint off by 4 cm, as a cycle-old state would be
    assert np.max(np.abs(back[:, 0] - x)) < 1e-9
    assert np.max(np.abs(back[:, 1] - y)) < 1e-9
    assert np.max(np.linalg.norm(path.to_world(back[:, 0], back[:, 1]) - world, axis=1)) < 1e-9


def test_arc_geometry_radius_and_heading() -> None:
    r = 0.67
    path = ReferencePath.constant(-1 / r)  # right turn: centre at (0, -r)
    y = np.linspace(0, 4, 50)
    centre = np.array([0.0, -r])
    for x in (-0.075, 0.0, 0.075):
        radius = np.linalg.norm(path.to_world(x, y) - centre, axis=1)
        # x points right = towards the centre of a right turn: the radius is r - x (Eq 20's r_c +/- w/2)
        assert np.allclose(radius, r - x, atol=1e-12)
    assert np.allclose(path.heading(y), -y / r)


def test_straight_is_the_limit_of_large_radius() -> None:
    y = np.linspace(0, 5, 101)
    x = np.full_like(y, 0.05)
    straight = ReferencePath.constant(0.0).to_world(x, y)
    assert np.allclose(straight, np.stack([y, -x], axis=1), atol=1e-15)
    for kappa in (1e-6, 1e-9, 1e-12):
        nearly = ReferencePath.constant(kappa).to_world(x, y)
        # The arc leaves the straight line by its sagitta, kappa y^2 / 2: the straight walk is the limit.
        assert np.max(np.abs(nearly - straight)) <= 0.5 * kappa * y[-1] ** 2 * 1.001 + 1e-15


@pytest.mark.parametrize("kappa", CURVATURES)
def test_velocity_map_is_the_time_derivative(kappa: float) -> None:
    path = ReferencePath.constant(kappa)
    t = np.linspace(0, 3, 3001)
    x, y = 0.05 * np.sin(2 * t), 0.5 * t + 0.05 * np.sin(7 * t)
    xdot, ydot = 0.1 * np.cos(2 * t), 0.5 + 0.35 * np.cos(7 * t)
    world = path.to_world(x, y)
    numeric = np.gradient(world, t, axis=0)
    exact = path.velocity_to_world(x, y, xdot, ydot)
    assert np.max(np.abs(numeric - exact)[2:-2]) < 1e-4
    back = path.velocity_to_irf(x, y, exact)
    assert np.allclose(back, np.stack([xdot, ydot], axis=1), atol=1e-12)


def test_point_beyond_the_centre_has_no_irf_coordinates() -> None:
    path = ReferencePath.constant(1 / 0.5)  # left turn, centre at (0, 0.5)
    with pytest.raises(InvalidRequestError, match="turn centre"):
        path.to_irf(np.array([0.0, 1.2]), 0.0)


def test_bad_segments_rejected() -> None:
    with pytest.raises(InvalidRequestError):
        ReferencePath.build([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(InvalidRequestError):
        ReferencePath.build([0.0], [float("nan")])


@pytest.mark.parametrize("kappa", [*CURVATURES, 1e-12, -1 / 0.2])
def test_scalar_maps_equal_the_vectorised_ones(kappa: float) -> None:
    """frame_at / state_to_world (the control cycle's scalar path) are to_world, heading, kappa and
    velocity_to_world, on every segment, across the segment starts and before the path."""
    path = ReferencePath.build([0.0, 0.7, 1.9], [kappa, -0.5 * kappa, 0.0], origin=(0.4, -1.0), heading0=-2.0)
    rng = np.random.default_rng(3)
    for y in [-0.2, 0.0, 0.7, 0.7 + 1e-12, 1.9, *rng.uniform(-0.5, 6.0, 40)]:
        x, xdot, ydot = rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0)
        px, py, alpha, k = path.frame_at(float(y))
        assert np.allclose([px, py], path.to_world(0.0, y), atol=1e-12, rtol=0.0)
        assert abs(alpha - float(path.heading(y))) < 1e-12 and k == float(path.kappa(y))
        state = path.state_to_world(x, float(y), xdot, ydot)
        assert np.allclose(state[:2], path.to_world(x, y), atol=1e-12, rtol=0.0)
        assert np.allclose(state[2:4], path.velocity_to_world(x, y, xdot, ydot), atol=1e-12, rtol=0.0)


@pytest.mark.parametrize("kappa", [*CURVATURES, -1 / 0.2])
def test_a_state_in_both_frames_is_the_vectorised_maps(kappa: float) -> None:
    """irf_state_to_world (compiled, the control cycle's view of its state) is to_world and
    velocity_to_world of the COM, to_world of the ZMP at its own arc length, and the heading and
    curvature at the COM, on every segment and before the path."""
    path = ReferencePath.build([0.0, 0.7, 1.9], [kappa, -0.5 * kappa, 0.0], origin=(0.4, -1.0), heading0=-2.0)
    rng = np.random.default_rng(5)
    for y in [-0.2, 0.0, 0.7, 1.9, *rng.uniform(-0.5, 6.0, 40)]:
        state = np.array([rng.uniform(-0.2, 0.2, 3), [y, rng.uniform(-1.0, 1.0), y + rng.uniform(-0.2, 0.2)]])
        rows, alpha, k = path.irf_state_to_world(state)
        (x, xdot, x_p), (_, ydot, y_p) = state
        assert np.array_equal(rows[:3], state.T)
        assert np.allclose(rows[3], path.to_world(x, y), atol=1e-12, rtol=0.0)
        assert np.allclose(rows[4], path.velocity_to_world(x, y, xdot, ydot), atol=1e-12, rtol=0.0)
        assert np.allclose(rows[5], path.to_world(x_p, y_p), atol=1e-12, rtol=0.0)
        assert abs(alpha - float(path.heading(y))) < 1e-12 and k == float(path.kappa(y))

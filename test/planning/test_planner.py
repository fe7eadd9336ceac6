"""The MPC planners on whole walks: AZR at every sample, bounded COM, the shift, and the physics."""

import dataclasses
import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import InfeasibleError, InvalidRequestError
from irf_gait_ros.planning.azr import halfplanes, signed_distance_inside
from irf_gait_ros.planning.mpc import AxisMpc, Horizon, Weights
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.metrics import world_lip_residual

CONFIG = load_config()
# The paper's own model: the plain LIP of Eqs 5-6, without the legs' momentum (planning/momentum.py).
PAPER = dataclasses.replace(CONFIG, mpc=dataclasses.replace(CONFIG.mpc, leg_momentum=False))
FAST = {"steps": 8, "radius_m": 0.67, "step_duration_s": 0.6, "direction": "right"}


def _request(**gait) -> WalkRequest:
    return WalkRequest.from_defaults(CONFIG.gait, **{**FAST, **gait})


def _run(model: str, config=CONFIG, **gait):
    planner = TurningWalkPlanner(config, _request(model=model, **gait))
    return planner, planner.run()


@pytest.fixture(scope="module")
def fast_plans():
    return {model: _run(model) for model in ("irf", "irf_full", "lip", "world")}


@pytest.fixture(scope="module")
def paper_plans():
    return {model: _run(model, PAPER) for model in ("irf", "irf_full", "lip", "world")}


def _world_lip_residual(log, omega: float, mask, planner) -> float:
    """``metrics.world_lip_residual`` of a plan over ``mask``: 0 for an exact LIP whose pendulum
    point is the ZMP shifted by the plan's legs' momentum (``planning/momentum.py``)."""
    com, zmp, t = log.array("com"), log.array("zmp"), log.array("t")
    return world_lip_residual(com, zmp, t, planner.impl.momentum.world, planner.config, mask)


@pytest.mark.parametrize("model", ["irf", "irf_full", "lip", "world"])
def test_zmp_inside_the_support_polygon_at_every_sample(fast_plans, model) -> None:
    planner, log = fast_plans[model]
    fs = planner.footsteps
    margin = CONFIG.mpc.zmp_margin_m
    worst = math.inf
    for row in log.rows:
        A, b = halfplanes(fs.support_polygon(row.t))
        worst = min(worst, float(signed_distance_inside(A, b, row.zmp)))
    assert worst >= margin - 1e-5, worst


@pytest.mark.parametrize("model", ["irf", "irf_full", "lip", "world"])
def test_com_stays_bounded_and_comes_to_rest(fast_plans, model) -> None:
    planner, log = fast_plans[model]
    com_irf, com_vel = log.array("com_irf"), log.array("com_vel")
    assert np.max(np.abs(com_irf[:, 0])) < 0.1  # never leaves the band between the feet
    end = planner.footsteps.footholds[-1].y_irf
    assert com_irf[-1, 1] == pytest.approx(end, abs=0.02)
    assert np.linalg.norm(com_vel[-1]) < 0.05
    assert planner.fallbacks == 0


def test_straight_walk_irf_equals_lip_exactly() -> None:
    irf_planner, irf = _run("irf", radius_m=math.inf, steps=6)
    _, lip = _run("lip", radius_m=math.inf, steps=6)
    # Same QP data to the bit: the shift of Eq 7 vanishes identically for r = inf ...
    assert np.all(irf_planner.impl.shift_ref == 0.0) and np.all(irf.array("dzmp") == 0.0)
    # ... so the plans are the same to the bit (the solver's answer does not depend on where its
    # workspace lands in memory: planning/qp_solver.py).
    for name in ("com", "com_vel", "zmp", "com_irf", "zmp_irf"):
        assert np.array_equal(irf.array(name), lip.array(name)), name


def test_shift_along_the_plan_is_v2h_over_gr(paper_plans) -> None:
    planner, log = paper_plans["irf"]
    robot = CONFIG.robot
    v = log.array("com_vel_irf")[:, 1]
    assert np.allclose(log.array("dzmp"), v**2 * robot.com_height_m / (robot.gravity_mps2 * 0.67), atol=1e-12)
    t = log.array("t")
    steady = (t > planner.footsteps.swings[0].t_end) & (t < planner.footsteps.swings[-1].t_start)
    mean_v = CONFIG.gait.step_length_m / FAST["step_duration_s"]
    expected = mean_v**2 * robot.com_height_m / (robot.gravity_mps2 * 0.67)
    assert np.mean(log.array("dzmp")[steady]) == pytest.approx(expected, rel=0.1)


def _steady_residuals(plans) -> dict[str, float]:
    """Each plan's world-frame LIP residual over the steady steps of the irf plan's walk."""
    planner, log = plans["irf"]
    t = log.array("t")
    steady = (t > planner.footsteps.swings[0].t_end) & (t < planner.footsteps.swings[-1].t_start)
    return {m: _world_lip_residual(lg, CONFIG.robot.omega, steady, p) for m, (p, lg) in plans.items()}


def test_irf_plan_obeys_the_world_lip_far_better_than_lip(fast_plans) -> None:
    residual = _steady_residuals(fast_plans)
    irf, lip, world = residual["irf"], residual["lip"], residual["world"]
    assert lip > 0.02  # the ignored shift, ~ v^2 h / (g r) = 3.7 cm
    assert irf < 0.35 * lip
    assert world < 0.1 * lip  # the point-mass model in the world is exact


def test_irf_com_shifts_towards_the_centre(paper_plans) -> None:
    _, irf = paper_plans["irf"]
    _, lip = paper_plans["lip"]
    shift = irf.array("com_irf")[:, 0] - lip.array("com_irf")[:, 0]  # right turn: centre at +x
    assert 0.025 < np.median(shift[300:-300]) < 0.05


def test_left_turn_is_the_mirror_of_the_right_turn(fast_plans) -> None:
    _, right = fast_plans["irf"]
    _, left = _run("irf", direction="left")
    r, m = right.array("com"), left.array("com")
    assert np.allclose(r[:, 0], m[:, 0], atol=1e-6) and np.allclose(r[:, 1], -m[:, 1], atol=1e-6)


def test_unknown_model_and_bad_state_are_typed_errors() -> None:
    with pytest.raises(InvalidRequestError, match="unknown model 'bogus'"):
        TurningWalkPlanner(CONFIG, WalkRequest(**{**_request().as_dict(), "model": "bogus"}))
    planner = TurningWalkPlanner(CONFIG, _request(model="irf"))
    with pytest.raises(InvalidRequestError, match="not finite"):
        planner.measure_com(np.array([np.nan, 0.0]), np.zeros(2), 1.0)


def test_infeasible_qp_raises_with_a_reason() -> None:
    mpc = CONFIG.mpc
    horizon = Horizon.build(mpc.control_period_s, mpc.horizon_sample_s, mpc.horizon_samples)
    axis = AxisMpc(CONFIG.robot.omega, horizon, Weights(1.0, 1e-4, 1.0), 1e-7, 200, "lateral")
    n = horizon.h.size
    zeros = np.zeros(n)
    # A COM running sideways at 3 m/s cannot be caught by a ZMP held within +-5 cm.
    with pytest.raises(InfeasibleError, match="lateral MPC: the QP has no solution"):
        axis.solve(np.array([0.0, 3.0, 0.0]), zeros, zeros, zeros, zeros - 0.05, zeros + 0.05, 0.0)
    with pytest.raises(InfeasibleError, match="empty"):
        axis.solve(np.zeros(3), zeros, zeros, zeros, zeros + 0.1, zeros - 0.1, 0.0)


@pytest.mark.parametrize("velocity", [3.0, -3.0, 0.1, -0.1])
def test_a_dcm_the_boxes_cannot_hold_is_moved_just_into_the_range_they_do(velocity: float) -> None:
    """``capture_gap``: Eq 14's horizon part over ZMP offsets each within its box spans a range of
    right-hand sides; a DCM outside it (the QP has no solution) moved by the gap has one; one
    inside is not moved."""
    mpc = CONFIG.mpc
    horizon = Horizon.build(mpc.control_period_s, mpc.horizon_sample_s, mpc.horizon_samples)
    omega = CONFIG.robot.omega
    axis = AxisMpc(omega, horizon, Weights(1.0, 1e-4, 1.0), 1e-7, 200, "lateral")
    zeros = np.zeros(horizon.h.size)
    lo, hi = zeros - 0.05, zeros + 0.05
    state = np.array([0.0, velocity, 0.0])
    gap = axis.capture_gap(state, zeros, lo, hi, 0.0)
    if abs(velocity) > 1.0:
        with pytest.raises(InfeasibleError):
            axis.solve(state, zeros, zeros, zeros, lo, hi, 0.0)
        assert gap * velocity < 0.0
        moved = state + np.array([0.0, omega * gap, 0.0])
        solution = axis.solve(moved, zeros, zeros, zeros, lo, hi, 0.0)
        assert np.all(solution.zmp >= lo - 1e-6) and np.all(solution.zmp <= hi + 1e-6)
        assert axis.capture_gap(moved, zeros, lo, hi, 0.0) == 0.0
    else:
        assert gap == 0.0


@pytest.mark.parametrize(
    ("model", "offset"), [("irf", -0.25), ("irf", 0.25), ("irf_full", -0.25), ("lip", 0.25)]
)
def test_a_foothold_moved_sideways_late_in_its_swing_is_recaptured_not_fallen_back_on(model, offset) -> None:
    """A foothold moved 25 cm across the path at 0.85 of its swing: the lateral QP from the plan's
    DCM has no solution; the planner moves that DCM into the range the moved boxes hold and solves
    every cycle after (before, it fell back on its last solution)."""
    planner = TurningWalkPlanner(CONFIG, _request(model=model))
    swing = planner.footsteps.swings[3]
    while planner.t < swing.t_start + 0.85 * (swing.t_end - swing.t_start):
        planner.cycle()
    planner.impl.shifts.move(swing.to_index, np.array([offset, 0.0]), planner.t)
    for _ in range(200):
        planner.cycle()
    assert planner.fallbacks == 0 and planner.recaptured >= 1


def test_failed_qp_mid_walk_falls_back_to_the_shifted_previous_solution() -> None:
    planner = TurningWalkPlanner(CONFIG, _request(model="irf"))
    for _ in range(400):
        planner.cycle()
    com, _ = planner.com_world()
    planner.measure_com(com, np.array([0.0, -3.0]), 1.0)  # a push no ZMP in the feet can absorb
    out = planner.cycle()
    assert "no solution" in out.fallback
    assert planner.fallbacks == 1


def test_irf_full_obeys_the_world_lip_as_well_as_the_world_model(fast_plans, paper_plans) -> None:
    """The full rotating-frame terms close the gap Eq 6 leaves: mapped to the world, an irf_full
    plan satisfies the point-mass LIP to within 2 mm RMS over the steady steps at 2 km/h on
    r 0.67 m (irf: ~1 cm), on the paper's LIP and with the legs' shift alike."""
    for plans in (paper_plans, fast_plans):
        residual = _steady_residuals(plans)
        full, irf, world = residual["irf_full"], residual["irf"], residual["world"]
        assert full <= 0.002 and full < 0.25 * irf, (full, irf)
        assert full < world + 0.0005, (full, world)


def test_straight_irf_full_is_lip() -> None:
    """No curvature, no rotating-frame term: irf_full plans what lip plans, to the solver's bits."""
    _, full = _run("irf_full", radius_m=math.inf, steps=6)
    _, lip = _run("lip", radius_m=math.inf, steps=6)
    for name in ("com", "com_vel", "zmp", "com_irf", "zmp_irf"):
        assert np.max(np.abs(full.array(name) - lip.array(name))) < 1e-9, name


def test_a_cycle_over_missed_periods_solves_once_and_stays_on_the_plan() -> None:
    """States were missed (a late robot loop): one cycle advances the plan over all the periods on
    one QP solve, so catching up costs one cycle; it ends within 1 mm of the cycles one by one."""
    one_by_one = TurningWalkPlanner(CONFIG, _request(model="irf"))
    caught_up = TurningWalkPlanner(CONFIG, _request(model="irf"))
    for _ in range(300):
        one_by_one.cycle()
        caught_up.cycle()
    solves = []
    original = caught_up.impl.solve
    caught_up.impl.solve = lambda *args: solves.append(1) or original(*args)
    for _ in range(5):
        one_by_one.cycle()
    caught_up.cycle(periods=5)
    assert len(solves) == 1 and caught_up.k == one_by_one.k == 305
    (com_a, vel_a), (com_b, vel_b) = one_by_one.com_world(), caught_up.com_world()
    assert np.linalg.norm(com_a - com_b) < 1e-3 and np.linalg.norm(vel_a - vel_b) < 0.01


@pytest.mark.parametrize("model", ["irf", "world"])
@pytest.mark.parametrize("radius", [0.67, math.inf])
def test_the_tail_integrals_of_a_walk_are_the_per_cycle_sums(model: str, radius: float) -> None:
    """Eq 14's tail, made for every cycle at once (FFT), equals its 1,000-term sum of each cycle,
    past the end of the timeline too (its last value held)."""
    planner = TurningWalkPlanner(CONFIG, _request(model=model, radius_m=radius, steps=4))
    impl, fs = planner.impl, planner.footsteps
    values = fs.zmp_ref + impl.momentum.irf
    fast = impl.tail_integrals(values)
    n, w, start = values.shape[0], impl.setup.tail_weights, impl.setup.tail_start
    for k in [0, 1, 377, n // 2, n - start - w.size, n - 300, n - 1]:
        idx = np.minimum(k + start + np.arange(w.size), n - 1)
        assert np.allclose(fast[k], w @ values[idx], atol=1e-12, rtol=0.0)


def test_the_feet_at_each_cycle_are_foot_state() -> None:
    """The control cycle's foot lookup (foot_at, from the whole walk's trajectory) is foot_state at
    that cycle's time, in swing and in stance, and after the walk."""
    fs = TurningWalkPlanner(CONFIG, _request(steps=5)).footsteps
    for k in range(0, fs.support.size, 7):
        for side in ("left", "right"):
            (p, yaw), (p_ref, yaw_ref) = fs.foot_at(side, k), fs.foot_state(side, k * fs.dt)
            assert np.allclose(p, p_ref, atol=1e-12, rtol=0.0) and abs(yaw - yaw_ref) < 1e-12


@pytest.mark.parametrize("model", ["irf", "irf_full"])
def test_the_legs_interval_means_are_the_means_over_each_interval(model: str) -> None:
    """momentum_over (compiled where no horizon sample is clipped) is, per horizon interval, the
    mean of the legs' shift over its control periods, and past the timeline's end its last value."""
    planner = TurningWalkPlanner(CONFIG, _request(model=model, steps=4))
    impl, steps = planner.impl, planner.horizon.control_steps
    n = impl.momentum.irf.shape[0]
    for k in [0, 1, 5, 377, n // 2, n - steps[-1] - 1, n - 40, n - 1]:
        idx = np.minimum(k + steps, n - 1)
        got = impl.momentum_over(idx, "irf")
        for j, end in enumerate(idx):
            start = max(int(end) - 1, 0) if j == 0 else int(idx[j - 1])
            expected = impl.momentum.irf[start:end].mean(axis=0) if end > start else impl.momentum.irf[start]
            assert np.allclose(got[j], expected, atol=1e-12, rtol=0.0), (k, j)


def test_irf_fulls_shifts_along_the_horizon_are_its_shifts_of_one_state() -> None:
    """The rotating-frame terms along the horizon (compiled, _shifts) are, row by row, those of the
    state now (drift_now, in scalar arithmetic): the same formulas, the legs' shift bent alike."""
    planner = TurningWalkPlanner(CONFIG, _request(model="irf_full", steps=4, radius_m=0.67))
    impl = planner.impl
    rng = np.random.default_rng(11)
    rows = 30
    lateral = np.column_stack(
        [rng.uniform(-0.1, 0.1, rows), rng.uniform(-0.3, 0.3, rows), rng.uniform(-0.1, 0.1, rows)]
    )
    y = rng.uniform(0.0, 3.0, rows)
    forward = np.column_stack([y, rng.uniform(0.2, 0.8, rows), y + rng.uniform(-0.15, 0.15, rows)])
    legs_irf, legs_world = rng.uniform(-0.05, 0.05, (rows, 2)), rng.uniform(-0.05, 0.05, (rows, 2))
    d_x, d_y = impl._shifts(lateral, forward, legs_irf, legs_world)
    for j in range(rows):
        one = impl.drift_now(np.array([lateral[j], forward[j]]), legs_irf[j], legs_world[j])
        assert np.allclose([d_x[j], d_y[j]], one, atol=1e-12, rtol=0.0), j

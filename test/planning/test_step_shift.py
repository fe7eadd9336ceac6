"""A foothold moved while walking (planning/step_shift.py): the AZR box, the MPC and the feet move
with it, and nothing moves while no foothold is moved."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.footsteps import SUPPORT_DOUBLE
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

CONFIG = load_config()
MOVE = np.array([-0.06, 0.04])  # IRF: 6 cm to the left, 4 cm further along the path


def _planner(model: str = "irf", **gait) -> TurningWalkPlanner:
    walk = {"steps": 8, "radius_m": 0.67, "step_duration_s": 0.6, "direction": "right", **gait}
    return TurningWalkPlanner(CONFIG, WalkRequest.from_defaults(CONFIG.gait, model=model, **walk))


def _landing(planner: TurningWalkPlanner, swing_number: int = 3):
    """The 3rd swing (a middle step), the foothold it lands on and the sample range it stands there
    alone (the other foot's single support)."""
    fs = planner.footsteps
    swing = fs.swings[swing_number]
    after = next(sw for sw in fs.swings if sw.t_start > swing.t_end)
    return swing, swing.to_index, (fs.index(after.t_start) + 1, fs.index(after.t_end) - 1)


def test_nothing_moves_while_no_foothold_is_moved():
    planner = _planner()
    fs, shifts = planner.footsteps, planner.impl.shifts
    idx = np.arange(0, fs.support.size, 97)
    move, tail = shifts.box_offsets(idx, 0)
    assert not shifts and not move.any() and not tail.any()
    for k in idx:
        for side, (position, yaw) in planner.soles_at(int(k)).items():
            planned = fs.foot_at(side, int(k))
            assert np.array_equal(position, planned[0]) and yaw == planned[1]


@pytest.mark.parametrize(("radius", "direction"), [(0.67, "right"), (1.06, "left"), (math.inf, "right")])
def test_a_moved_foothold_carries_its_box_and_its_foot(radius: float, direction: str):
    planner = _planner(radius_m=radius, direction=direction)
    fs, shifts = planner.footsteps, planner.impl.shifts
    swing, index, (first, last) = _landing(planner)
    shifts.move(index, MOVE)
    # Its own single support: its whole box moves; before it lands, none of it.
    alone = np.arange(first, last + 1)
    move, _ = shifts.box_offsets(alone, 0)
    assert np.allclose(move, MOVE)
    before = np.arange(fs.index(swing.t_start) - 20, fs.index(swing.t_end) - 1)
    assert not shifts.box_offsets(before, 0)[0].any()
    # The double support after it lands hands the box over linearly: shares between 0 and 1.
    handing = np.arange(fs.index(swing.t_end) + 1, first - 1)
    shares = shifts.share(index, handing)
    assert np.all((shares > 0.0) & (shares < 1.0)) and np.all(np.diff(shares) > 0.0)
    # The foot stands on the moved foothold: the IRF point moved, turned with the path there.
    f = fs.footholds[index]
    position, yaw = planner.soles_at(first)[f.side]
    moved = fs.path.to_world(f.x_irf + MOVE[0], f.y_irf + MOVE[1])
    assert np.allclose(position[:2], moved, atol=1e-12) and position[2] == 0.0
    assert yaw == pytest.approx(float(fs.path.heading(f.y_irf + MOVE[1])) - f.phi, abs=1e-12)
    # Mid-swing it is on its way: part of the offset; at lift-off none.
    mid = fs.index(0.5 * (swing.t_start + swing.t_end))
    share = shifts.foot_share(index, mid * fs.dt)
    assert 0.0 < share < 1.0
    assert shifts.foot_share(index, swing.t_start) == 0.0
    # The other foot does not move.
    other = "left" if f.side == "right" else "right"
    assert np.array_equal(planner.soles_at(first)[other][0], fs.foot_at(other, first)[0])


@pytest.mark.parametrize("model", ["irf", "lip", "world"])
def test_the_mpc_plans_its_zmp_onto_the_moved_foothold(model: str):
    """Walked open loop with the foothold moved before its swing, every planned ZMP of its single
    support lies in the moved box (IRF), and the walk ends."""
    planner = _planner(model)
    fs = planner.footsteps
    _, index, (first, last) = _landing(planner)
    planner.impl.shifts.move(index, MOVE)
    zmp = {}
    while not planner.done:
        out = planner.cycle()
        k = planner.k
        if first <= k <= last:
            zmp[k] = out.zmp_irf
    assert len(zmp) == last - first + 1
    lo, hi = fs.zmp_lo + MOVE, fs.zmp_hi + MOVE
    for k, p in zmp.items():
        assert np.all(p >= lo[k] - 1e-6) and np.all(p <= hi[k] + 1e-6), (k, p, lo[k], hi[k])
    # Against the same walk unmoved, that support's ZMP moved the way the foothold did.
    unmoved = _planner(model)
    planned = {}
    while not unmoved.done:
        out = unmoved.cycle()
        if first <= unmoved.k <= last:
            planned[unmoved.k] = out.zmp_irf
    shift = np.mean(list(zmp.values()), axis=0) - np.mean(list(planned.values()), axis=0)
    assert shift[0] < -0.01 and shift[1] > 0.005, shift
    assert fs.support[last] != SUPPORT_DOUBLE


def test_a_change_of_walk_keeps_the_footholds_moved_that_it_keeps():
    planner = _planner()
    fs = planner.footsteps
    swing, index, _ = _landing(planner)
    planner.impl.shifts.move(index, MOVE)
    while planner.t < swing.t_start + 0.05:
        planner.cycle()
    from irf_gait_ros.planning.footsteps import replan_footsteps

    changed = replan_footsteps(fs, planner.t, fs.request.replace(radius_m=1.0))
    taken = TurningWalkPlanner(CONFIG, changed.request, changed)
    taken.continue_from(planner)
    # The foot goes where it went; the new walk's path bends elsewhere beyond its next step, so the
    # same world point has an IRF offset a few mm from the old one.
    assert np.allclose(
        taken.impl.shifts.moved[index].offset_world, planner.impl.shifts.moved[index].offset_world
    )
    assert np.allclose(taken.impl.shifts.offset(index), MOVE, atol=0.005)
    k = planner.k + 60
    assert np.allclose(taken.soles_at(k)[swing.side][0], planner.soles_at(k)[swing.side][0], atol=1e-9)


@pytest.mark.parametrize("first_phase", [0.2, 0.6])
def test_a_foothold_moved_in_its_swing_retargets_the_foot_without_a_jump(first_phase: float):
    """Moved twice during its swing, the foot's offset keeps its value and its rate through each
    change (a cubic from where it is), and the foot lands on the last target at rest. Scaling the
    lift-off's smoothstep by the new offset would have jumped it by the smoothstep of the change."""
    planner = _planner()
    fs, shifts = planner.footsteps, planner.impl.shifts
    swing, index, _ = _landing(planner)
    side = fs.footholds[index].side
    t_first = swing.t_start + first_phase * (swing.t_end - swing.t_start)
    t_second = 0.5 * (t_first + swing.t_end)
    shifts.move(index, MOVE, t_first)
    value, rate = shifts.foot_offset(index, t_first)
    assert not value.any() and not rate.any()  # it starts from where the foot is: unmoved, at rest
    before = shifts.foot_offset(index, t_second)
    shifts.move(index, -0.5 * MOVE, t_second)
    after = shifts.foot_offset(index, t_second)
    assert np.allclose(before[0], after[0], atol=1e-12) and np.allclose(before[1], after[1], atol=1e-12)
    assert np.linalg.norm(before[1][:2]) > 0.05  # it was on its way (m/s)
    target = shifts.moved[index].offset_world
    landed, at_rest = shifts.foot_offset(index, swing.t_end)
    assert np.allclose(landed[:2], target, atol=1e-12) and np.allclose(at_rest, 0.0, atol=1e-12)
    k_end = fs.index(swing.t_end)
    assert np.allclose(planner.soles_at(k_end)[side][0][:2] - fs.foot_at(side, k_end)[0][:2], target)
    # Per cycle the reference moves smoothly: nowhere near the 1-4 cm jump of the scaled smoothstep.
    ks = range(fs.index(t_first), k_end + 1)
    path = np.array([planner.soles_at(k)[side][0][:2] - fs.foot_at(side, k)[0][:2] for k in ks])
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 0.006


def test_a_footholds_eq14_weight_grows_to_its_landing_and_is_its_share_where_the_walk_ends():
    """``anticipation``: omega int exp(-omega tau) share(t + tau) dtau, the part of a foothold's move
    the DCM of a plan held in the moved boxes carries."""
    planner = _planner()
    plan, shifts, omega = planner.footsteps, planner.impl.shifts, CONFIG.robot.omega
    last = len(plan.footholds) - 1
    swing = next(sw for sw in plan.swings if sw.to_index == 4)
    ks = [plan.index(t) for t in np.linspace(swing.t_start, swing.t_end, 6)]
    weights = [shifts.anticipation(4, k, omega) for k in ks]
    assert all(0.0 < w < 1.0 for w in weights) and np.all(np.diff(weights) > 0.0)
    # At lift-off the weight is the share's, discounted by the DCM's growth to touch-down.
    growth = math.exp(omega * (swing.t_end - swing.t_start))
    assert weights[0] == pytest.approx(weights[-1] / growth, rel=0.05)
    # Standing at the end, the last two footholds share the box: each carries half of the DCM.
    end = plan.support.size - 1
    assert shifts.anticipation(last, end, omega) == pytest.approx(0.5, abs=1e-6)
    assert shifts.anticipation(last - 1, end, omega) == pytest.approx(0.5, abs=1e-6)
    assert shifts.anticipation(0, plan.support.size - 1, omega) == 0.0

"""The legs' momentum as a known ZMP shift along the plan (planning/momentum.py)."""

import dataclasses
import math

import numpy as np

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.footsteps import plan_footsteps
from irf_gait_ros.planning.momentum import leg_momentum_shift
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

CONFIG = load_config()


def _plan(**gait):
    return plan_footsteps(WalkRequest.from_defaults(CONFIG.gait, **{"steps": 8, **gait}), CONFIG)


def test_standing_still_the_legs_make_no_shift_and_walking_they_do() -> None:
    fs = _plan(radius_m=math.inf)
    shift = leg_momentum_shift(fs, CONFIG)
    # Standing, before the COM starts to move (its reference is smoothed over 1 / omega: 3 sigma).
    before = int((fs.swings[0].t_start - 3.0 / CONFIG.robot.omega) / fs.dt)
    assert np.max(np.abs(shift.irf[:before])) < 1e-6
    steady = slice(int(fs.swings[1].t_start / fs.dt), int(fs.swings[-2].t_end / fs.dt))
    forward = np.sqrt(np.mean(shift.irf[steady, 1] ** 2))
    # The swing leg (~8 kg) sweeping ~0.66 m below the COM in 0.48 s: a few cm of ZMP.
    assert 0.02 < forward < 0.09, forward
    # Straight, the IRF is the world turned by the heading: the two frames agree.
    assert np.allclose(shift.world[:, 0], shift.irf[:, 1], atol=1e-12)


def test_left_turn_mirrors_the_right_turn() -> None:
    right = leg_momentum_shift(_plan(radius_m=0.67, direction="right"), CONFIG).irf
    left = leg_momentum_shift(_plan(radius_m=0.67, direction="left"), CONFIG).irf
    assert np.allclose(right[:, 1], left[:, 1], atol=1e-9)  # forward: the same
    assert np.allclose(right[:, 0], -left[:, 0], atol=1e-9)  # lateral (x right): mirrored


def test_off_the_planner_is_the_papers_lip() -> None:
    paper = dataclasses.replace(CONFIG, mpc=dataclasses.replace(CONFIG.mpc, leg_momentum=False))
    request = WalkRequest.from_defaults(CONFIG.gait, steps=2, radius_m=0.67)
    planner = TurningWalkPlanner(paper, request)
    assert np.all(planner.impl.momentum.irf == 0.0) and np.all(planner.impl.momentum.world == 0.0)

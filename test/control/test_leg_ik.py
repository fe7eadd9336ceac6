"""The closed-form leg IK against Pinocchio: forward kinematics of its angles, and the Gauss-Newton
whole-body IK as the oracle of the whole-body solve."""

import numpy as np
import pinocchio as pin
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.leg_ik import AnalyticIk
from irf_gait_ros.control.whole_body import make_ik

CONFIG = load_config()


def _targets(rng: np.random.Generator, h: float) -> tuple[np.ndarray, float, dict]:
    yaw = rng.uniform(-3.0, 3.0)
    com = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), h + rng.uniform(-0.04, 0.01)])
    c, s = np.cos(yaw), np.sin(yaw)
    soles = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        offset = np.array([rng.uniform(-0.15, 0.15), sign * 0.075 + rng.uniform(-0.03, 0.03)])
        xy = com[:2] + np.array([[c, -s], [s, c]]) @ offset
        soles[side] = (np.array([xy[0], xy[1], rng.uniform(0.0, 0.06)]), yaw + rng.uniform(-0.35, 0.35))
    return com, yaw, soles


def _worst_error(ik: AnalyticIk, q: np.ndarray, com: np.ndarray, yaw: float, soles: dict) -> float:
    model, data = ik.model, ik.model.createData()
    pin.framesForwardKinematics(model, data, q)
    errors = [np.linalg.norm(pin.centerOfMass(model, data, q) - com)]
    for side, (p, y) in soles.items():
        placement = data.oMf[ik.sole_ids[side]]
        errors.append(np.linalg.norm(placement.translation - p))
        errors.append(np.linalg.norm(pin.log3(placement.rotation.T @ pin.rpy.rpyToMatrix(0.0, 0.0, y))))
    pelvis = data.oMf[ik.oracle.base_id].rotation
    errors.append(np.linalg.norm(pin.log3(pelvis.T @ pin.rpy.rpyToMatrix(0.0, 0.0, yaw))))
    return float(max(errors))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_closed_form_reaches_com_soles_and_pelvis_exactly(seed: int) -> None:
    """Random stances (walking, turning, a foot lifted, any heading): every task to 0.2 um."""
    ik = AnalyticIk(make_ik(CONFIG))
    rng = np.random.default_rng(seed)
    for _ in range(60):
        com, yaw, soles = _targets(rng, CONFIG.robot.com_height_m)
        result = ik.solve(com, yaw, soles)
        assert result.position_error_m < 2e-7 and result.orientation_error_rad == 0.0
        assert _worst_error(ik, result.q, com, yaw, soles) < 2e-7


def test_it_agrees_with_the_gauss_newton_oracle_on_the_legs() -> None:
    """The same targets solved to convergence by WholeBodyIk: the leg angles agree (the oracle
    lets the upper body help the COM a little, under its posture weight, hence 1e-4 rad)."""
    ik, oracle = AnalyticIk(make_ik(CONFIG)), make_ik(CONFIG)
    rng = np.random.default_rng(7)
    for _ in range(20):
        com, yaw, soles = _targets(rng, CONFIG.robot.com_height_m)
        mine, theirs = ik.solve(com, yaw, soles), oracle.solve(com, yaw, soles, max_iterations=100)
        assert theirs.position_error_m < 1e-5
        assert np.max(np.abs(mine.joints[:12] - theirs.joints[:12])) < 1e-4


def test_out_of_reach_says_so_with_the_real_error() -> None:
    """A sole 30 cm below a straight leg's reach: the knee straightens, and the error is measured."""
    ik = AnalyticIk(make_ik(CONFIG))
    com = np.array([0.0, 0.0, CONFIG.robot.com_height_m])
    soles = {"left": (np.array([0.0, 0.075, -0.3]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}
    result = ik.solve(com, 0.0, soles)
    assert result.position_error_m > 0.05
    assert abs(result.position_error_m - _worst_error(ik, result.q, com, 0.0, soles)) < 1e-6

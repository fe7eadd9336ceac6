"""Inverse-dynamics feedforward: contact wrenches consistent with the motion, and the attitude map."""

import numpy as np
import pinocchio as pin
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.whole_body import make_ik
from irf_gait_ros.robot.description import actuated_joint_names
from irf_gait_ros.robot.dynamics import InverseDynamics, reference_wrenches, support_shares

CONFIG = load_config()
SOLES = {"left": (np.array([0.0, 0.075, 0.0]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}
WEIGHT = CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2
HALF = (CONFIG.robot.foot_length_m / 2, CONFIG.robot.foot_width_m / 2)


@pytest.fixture(scope="module")
def setup():
    ik = make_ik(CONFIG)
    q = ik.solve(np.array([0.01, 0.02, 0.8]), 0.0, SOLES, max_iterations=100).q
    return ik, InverseDynamics(ik.model, ik.sole_ids, actuated_joint_names()), q


def test_shares_follow_the_zmp_between_the_soles() -> None:
    assert support_shares(np.array([0.0, 0.075]), SOLES, None) == pytest.approx({"left": 1.0, "right": 0.0})
    assert support_shares(np.array([0.03, 0.0]), SOLES, None) == pytest.approx({"left": 0.5, "right": 0.5})
    assert support_shares(np.zeros(2), SOLES, "right") == {"left": 0.0, "right": 1.0}


def test_reference_wrench_puts_the_weight_at_the_zmp() -> None:
    zmp = np.array([0.02, 0.03])
    w = reference_wrenches(
        CONFIG.robot.mass_kg, CONFIG.robot.gravity_mps2, zmp, np.zeros(2), SOLES, None, HALF
    )
    force = w["left"][:3] + w["right"][:3]
    assert force == pytest.approx([0.0, 0.0, WEIGHT])
    # The centre of pressure of both feet: moment about the origin over the vertical force.
    moment = sum(w[s][3:] + np.cross(SOLES[s][0], w[s][:3]) for s in SOLES)
    assert np.array([-moment[1], moment[0]]) / force[2] == pytest.approx(zmp, abs=1e-12)


def test_standing_wrenches_carry_the_weight_and_leave_no_base_residual(setup) -> None:
    ik, dyn, q = setup
    zeros = np.zeros(ik.model.nv)
    com = ik.com(q)
    ref = reference_wrenches(
        CONFIG.robot.mass_kg, CONFIG.robot.gravity_mps2, com[:2], np.zeros(2), SOLES, None, HALF
    )
    ff = dyn.feedforward(q, zeros, zeros, ref)
    assert ff.base_residual < 1e-8
    assert ff.wrenches["left"][2] + ff.wrenches["right"][2] == pytest.approx(WEIGHT, rel=1e-9)
    # The consistent wrench differs from the LIP reference only by what the real body needs.
    assert abs(ff.wrenches["left"][2] - ref["left"][2]) < 0.05 * WEIGHT
    # Applying these torques and wrenches gives zero acceleration: M a + h = S^T tau + J^T w at a = 0.
    tau_full = np.zeros(ik.model.nv)
    tau_full[dyn.v_index] = ff.torques
    data = ik.model.createData()
    pin.computeJointJacobians(ik.model, data, q)
    pin.updateFramePlacements(ik.model, data)
    for side, fid in ik.sole_ids.items():
        jac = pin.getFrameJacobian(ik.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau_full += jac.T @ ff.wrenches[side]
    acc = pin.aba(ik.model, data, q, zeros, tau_full)
    assert np.abs(acc).max() < 1e-6


def test_single_support_moves_all_the_load_to_the_stance_foot(setup) -> None:
    ik, dyn, q = setup
    zeros = np.zeros(ik.model.nv)
    ref = reference_wrenches(
        CONFIG.robot.mass_kg, CONFIG.robot.gravity_mps2, np.array([0.0, 0.075]), np.zeros(2), SOLES, "left",
        HALF,
    )  # fmt: skip
    ff = dyn.feedforward(q, zeros, zeros, ref)
    assert np.all(ff.wrenches["right"] == 0.0)
    assert ff.wrenches["left"][2] == pytest.approx(WEIGHT, rel=1e-9) and ff.base_residual < 1e-8


def test_pelvis_torques_do_the_work_of_the_wrench_on_the_pelvis(setup) -> None:
    """Virtual work: for any stance-leg motion with the sole fixed, tau . qdot = F . v + M . omega
    of the pelvis (world axes)."""
    ik, dyn, q = setup
    model, data = ik.model, ik.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, ik.sole_ids["left"], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    cols = dyn.v_index[dyn.leg_columns["left"]]
    rng = np.random.default_rng(3)
    force, moment = np.array([40.0, -25.0, 10.0]), np.array([12.0, -30.0, 5.0])
    tau = dyn.pelvis_torques(q, {"left": 1.0, "right": 0.0}, force, moment)
    assert np.all(tau[dyn.leg_columns["right"]] == 0.0)
    for _ in range(5):
        v = np.zeros(model.nv)
        v[cols] = rng.normal(size=cols.size)
        v[:6] = np.linalg.solve(jac[:, :6], -jac[:, cols] @ v[cols])  # the sole stays still
        base_rotation = data.oMf[ik.base_id].rotation
        # Pinocchio's free-flyer velocity is the base frame's, at the base origin, in base axes.
        velocity, omega = base_rotation @ v[:3], base_rotation @ v[3:6]
        assert tau @ v[dyn.v_index] == pytest.approx(force @ velocity + moment @ omega, rel=1e-9)


def test_the_base_rows_inverse_is_the_linear_solve(setup) -> None:
    """solve_base_transpose (the closed form of J_b^-T) equals numpy's solve, at turned and tilted
    base poses."""
    from irf_gait_ros.robot.dynamics import solve_base_transpose

    ik, _, q0 = setup
    model, data = ik.model, ik.model.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = q0.copy()
        q[:3] += rng.normal(size=3) * 0.3
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.uniform(-0.4, 0.4, 2), rng.uniform(-3, 3))).coeffs()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for frame in ik.sole_ids.values():
            jac = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            wrench = rng.normal(size=6) * 100.0
            expected = np.linalg.solve(jac[:, :6].T, wrench)
            assert np.allclose(solve_base_transpose(jac, wrench), expected, atol=1e-9, rtol=0.0)

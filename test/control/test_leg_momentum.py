"""The planner's model of the legs' momentum against the whole body's, from Pinocchio."""

import numpy as np
import pinocchio as pin

from irf_gait_ros.config import load_config
from irf_gait_ros.control.whole_body import make_ik
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import WalkSession

CONFIG = load_config()


def test_hip_height_is_the_standing_postures() -> None:
    ik = make_ik(CONFIG)
    soles = {"left": (np.array([0.0, 0.075, 0.0]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}
    result = ik.solve(np.array([0.0, 0.0, CONFIG.robot.com_height_m]), 0.0, soles, max_iterations=100)
    pin.forwardKinematics(ik.model, ik.data, result.q)
    hip = ik.data.oMi[ik.model.getJointId("left_hip_pitch")].translation
    assert abs(hip[2] - CONFIG.mpc.hip_height_m) < 0.01


def test_reduced_legs_predict_the_whole_body_centroidal_momentum() -> None:
    """Along a planned 2 km/h turn, the ZMP shift of the whole body's centroidal angular momentum
    (Pinocchio, on the IK of each cycle's COM and soles) is what planning/momentum.py predicts."""
    session = WalkSession(CONFIG)
    session.request(WalkRequest.from_defaults(CONFIG.gait, steps=6, radius_m=0.67, step_duration_s=0.6))
    ik, dt = make_ik(CONFIG), CONFIG.mpc.control_period_s
    model, data = ik.model, ik.model.createData()
    planner = session.planner
    predicted = planner.impl.momentum.world
    momenta, ks, q_last = [], [], None
    while session.walking:
        k = planner.k
        cycle = session.cycle()
        q = ik.solve(cycle.com, cycle.yaw, cycle.soles, max_iterations=3).q
        v = pin.difference(model, q_last, q) / dt if q_last is not None else np.zeros(model.nv)
        q_last = q
        pin.computeCentroidalMomentum(model, data, q, v)
        momenta.append(np.array(data.hg.angular))
        ks.append(k)
    rate = np.gradient(np.array(momenta), dt, axis=0)
    whole_body = np.stack([rate[:, 1], -rate[:, 0]], axis=1) / (
        CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2
    )
    fs = planner.footsteps
    steady = slice(int(fs.swings[1].t_start / dt), int(fs.swings[-2].t_end / dt))
    mine, theirs = predicted[np.array(ks)][steady], whole_body[steady]
    for axis in range(2):
        corr = np.corrcoef(mine[:, axis], theirs[:, axis])[0, 1]
        ratio = np.sqrt(np.mean(mine[:, axis] ** 2)) / np.sqrt(np.mean(theirs[:, axis] ** 2))
        assert corr > 0.85 and 0.7 < ratio < 1.3, (axis, corr, ratio)

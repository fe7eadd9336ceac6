"""The kinematic-inertial estimator against the simulator's ground truth (noise on, as by default)."""

import numpy as np

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.estimation.kinematic_inertial import KinematicInertialEstimator
from irf_gait_ros.planning.request import WalkRequest
from sim_bridge.simulation import SimulatedRobot

CONFIG = load_config()


def test_standing_estimate_is_the_truth_to_a_millimetre() -> None:
    assert CONFIG.sim.sensor_noise
    controller = GaitController(CONFIG)
    robot = SimulatedRobot(CONFIG)
    try:
        sample = robot.place_and_settle(controller.standing_command().joints)
        estimator = KinematicInertialEstimator(CONFIG)
        errors, velocities = [], []
        for _ in range(100):
            estimate = estimator.update(sample.sensors)
            errors.append(estimate.com - sample.com)
            velocities.append(estimate.com_velocity - sample.com_vel)
            for side in ("left", "right"):
                assert np.linalg.norm(estimate.soles[side][0] - sample.sole[side]) < 0.003
            assert estimate.contact_weights["left"] > 0.3 and estimate.contact_weights["right"] > 0.3
            sample = robot.advance()
    finally:
        robot.close()
    assert np.sqrt(np.mean(np.sum(np.array(errors) ** 2, axis=1))) < 0.002
    assert np.sqrt(np.mean(np.sum(np.array(velocities) ** 2, axis=1))) < 0.01


def test_walking_estimate_follows_the_truth() -> None:
    """A closed-loop turn on the estimator's state (2 km/h, r 0.67 m): COM within 5 mm RMS, its
    velocity within 3 cm/s RMS of the simulator's (the issue's figures)."""
    from irf_gait_ros.tools.sim_run import closed_loop_errors, run_sim

    request = WalkRequest.from_defaults(CONFIG.gait, steps=4, radius_m=0.67, step_duration_s=0.6)
    result = run_sim(CONFIG, request)
    assert not result.fell and result.steps_completed == 4
    errors = closed_loop_errors(result)
    assert errors["estimator_com_err_rms_m"] < 0.005, errors
    assert errors["estimator_com_vel_err_rms_mps"] < 0.03, errors


def test_with_no_foot_loaded_the_last_velocity_holds() -> None:
    """A bounce (both feet unloaded for a cycle): the pelvis keeps the velocity the contacts gave
    the cycle before, rather than stopping dead (which put the COM velocity off by the body's
    whole speed)."""
    from irf_gait_ros.robot.interface import ImuReading, SensorReadings

    estimator = KinematicInertialEstimator(CONFIG)
    rng = np.random.default_rng(5)
    n = estimator.q_index.size
    joints, rates = rng.uniform(-0.2, 0.2, n), rng.uniform(-1.0, 1.0, n)
    imu = ImuReading(np.eye(3), np.zeros(3), np.array([0.0, 0.0, 9.81]))
    loaded = {"left": np.array([0.0, 0.0, 250.0, 0.0, 0.0, 0.0]), "right": np.array([0, 0, 250.0, 0, 0, 0])}
    unloaded = {side: np.zeros(6) for side in loaded}
    walking = estimator.update(SensorReadings(0.0, joints, rates, np.zeros(n), imu, loaded))
    assert np.linalg.norm(walking.base_velocity) > 0.05
    bounced = estimator.update(SensorReadings(0.004, joints, rates, np.zeros(n), imu, unloaded))
    assert not any(bounced.contact_weights.values())
    assert np.allclose(bounced.base_velocity, walking.base_velocity, atol=1e-12)

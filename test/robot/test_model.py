"""One Pinocchio model of the robot per process, shared by every consumer of the description."""

import numpy as np
import pinocchio as pin

from irf_gait_ros.config import load_config
from irf_gait_ros.control.whole_body import WholeBodyController
from irf_gait_ros.estimation.kinematic_inertial import KinematicInertialEstimator
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.robot.model import floating_base_model, sole_frames_of
from irf_gait_ros.robot.placement import base_pose_on_floor

CONFIG = load_config()


def test_the_ik_the_dynamics_and_the_estimator_share_one_model() -> None:
    model, sole_ids = floating_base_model(CONFIG)
    controller = WholeBodyController(CONFIG)
    estimator = KinematicInertialEstimator(CONFIG)
    assert controller.ik.model is model
    assert controller.dynamics.model is model
    assert estimator.model is model
    assert controller.ik.data is not estimator.data  # each its own data
    assert sorted(sole_ids) == sorted(SIDES)
    # the sole frames are added once: a second consumer does not add them again
    assert sum(f.name.endswith("_sole") for f in model.frames) == len(SIDES)


def test_the_shared_model_is_the_descriptions() -> None:
    """Built once, the same as one built on its own from the URDF with the same soles."""
    model, sole_ids = floating_base_model(CONFIG)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    sole = data.oMf[sole_ids["left"]]
    link, depth = sole_frames_of(CONFIG)["left"]
    foot = data.oMf[model.getFrameId(link)]
    assert np.allclose(sole.translation, foot.translation - depth * foot.rotation[:, 2], atol=1e-12)
    position, quaternion = base_pose_on_floor(CONFIG, np.zeros(model.nq - 7))
    assert np.isfinite(position).all() and np.isclose(np.linalg.norm(quaternion), 1.0)

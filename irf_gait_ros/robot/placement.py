"""Where the robot stands on the floor for a joint posture: its base pose, by forward kinematics.

A robot description's own use of Pinocchio (as a URDF's consumer, no controller): the simulator
places the robot in the posture it is first commanded, soles level on the floor about the origin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import SIDES, actuated_joint_names, foot_link
from irf_gait_ros.robot.model import floating_base_model

FloatArray = NDArray[np.float64]


def base_pose_on_floor(config: Config, joint_positions: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Base (pelvis frame) position and quaternion xyzw that put both soles' centres, in the
    posture ``joint_positions`` (rad, actuated order), with their midpoint at the world origin on
    the floor, the left sole's axes those of the world."""
    model, _ = floating_base_model(config)
    data = model.createData()
    q = pin.neutral(model)
    for name, angle in zip(actuated_joint_names(), joint_positions, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = angle
    pin.framesForwardKinematics(model, data, q)
    below = pin.SE3(np.eye(3), np.array([0.0, 0.0, -config.sim.ankle_height_m]))
    soles = {s: data.oMf[model.getFrameId(foot_link(s))] * below for s in SIDES}
    middle = pin.SE3(soles["left"].rotation, 0.5 * (soles["left"].translation + soles["right"].translation))
    base = middle.inverse()  # the base pose in a frame whose origin is the soles' midpoint
    return base.translation.copy(), quaternion_xyzw(base.rotation)

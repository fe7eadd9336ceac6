"""The robot description as a floating-base Pinocchio model, with a frame at the centre of each sole.

Shared by the robot's own stack: the whole-body IK (``control/``) and the state estimator
(``estimation/``) see the same kinematics, and the same sole frames the F/T wrenches are given in.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.description import SIDES, actuated_joint_names, build_urdf, foot_link

FloatArray = NDArray[np.float64]


def add_sole_frames(model: pin.Model, sole_frames: dict[str, tuple[str, float]]) -> dict[str, int]:
    """Add ``<side>_sole`` frames (side -> (foot link, sole depth below the link origin, m)) to
    ``model``; returns their frame ids. Create the model's Data after this."""
    ids: dict[str, int] = {}
    for side, (link, depth) in sole_frames.items():
        parent = model.getFrameId(link)
        frame = model.frames[parent]
        placement = frame.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, -depth]))
        ids[side] = model.addFrame(
            pin.Frame(f"{side}_sole", frame.parentJoint, parent, placement, pin.FrameType.OP_FRAME)
        )
    return ids


def sole_frames_of(config: Config) -> dict[str, tuple[str, float]]:
    """Each side's foot link and its sole's depth below the link origin (m)."""
    return {s: (foot_link(s), config.sim.ankle_height_m) for s in SIDES}


def floating_base_model(config: Config) -> tuple[pin.Model, dict[str, int]]:
    """The description's model on a free-flyer base, with its sole frames (side -> frame id)."""
    model = pin.buildModelFromXML(build_urdf(config), pin.JointModelFreeFlyer())
    return model, add_sole_frames(model, sole_frames_of(config))


def joint_indices(model: pin.Model) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Configuration and velocity indices of the actuated joints, in actuated_joint_names() order."""
    joints = [model.joints[model.getJointId(n)] for n in actuated_joint_names()]
    return np.array([j.idx_q for j in joints]), np.array([j.idx_v for j in joints])

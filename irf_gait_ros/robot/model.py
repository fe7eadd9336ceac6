"""The robot description as a floating-base Pinocchio model, with a frame at the centre of each sole.

One model per process, built once from the description and shared (``floating_base_model``): the
whole-body IK and the dynamics (``control/``), the state estimator (``estimation/``) and the floor
placement see the same kinematics, and the same sole frames the F/T wrenches are given in. The
model is read only; each consumer makes its own ``pin.Data``.
"""

from __future__ import annotations

import functools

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
    """The description's model on a free-flyer base, with its sole frames (side -> frame id): the
    process's one model of the robot (the same object for every consumer of the same description).
    Read only: make a ``pin.Data`` of it for each use."""
    return _model_of(build_urdf(config), tuple(sorted(sole_frames_of(config).items())))


@functools.lru_cache(maxsize=4)
def _model_of(
    urdf: str, sole_frames: tuple[tuple[str, tuple[str, float]], ...]
) -> tuple[pin.Model, dict[str, int]]:
    """Built once per description (the URDF text and the soles): parsing the URDF is the cost."""
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    return model, add_sole_frames(model, dict(sole_frames))


def joint_indices(model: pin.Model) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Configuration and velocity indices of the actuated joints, in actuated_joint_names() order."""
    joints = [model.joints[model.getJointId(n)] for n in actuated_joint_names()]
    return np.array([j.idx_q for j in joints]), np.array([j.idx_v for j in joints])

"""A rotation matrix's unit quaternion, by Pinocchio, in the order ROS and Pinocchio's free flyer
store it: ``(x, y, z, w)``.

``pin.Quaternion(R)`` (Pinocchio 4.1, eigenpy) leaks the 3x3 matrix it converts: 80 B per call,
which at three calls per 4 ms control period (the IMU message, the estimator, the IK) grew the
bridge and the robot stack by some 2.5 MB a minute. ``SE3ToXYZQUAT`` of an ``SE3`` built from the
same matrix gives the same quaternion (Pinocchio's own conversion) with nothing left behind, in the
same time (2.5 us). ``test/robot/test_attitude.py`` checks both.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
_ORIGIN = np.zeros(3)


def quaternion_xyzw(rotation: ArrayLike) -> FloatArray:
    """The unit quaternion ``(x, y, z, w)`` of the rotation matrix ``rotation`` (3x3)."""
    return pin.SE3ToXYZQUAT(pin.SE3(np.asarray(rotation, float), _ORIGIN))[3:]

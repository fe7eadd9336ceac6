"""What the robot's hardware takes and gives, as plain values (no ROS, no simulator).

The controller sends a :class:`JointCommand` every control cycle; the hardware (or the simulator
standing in for it) runs each joint's impedance servo on it. The pelvis IMU gives a
:class:`PelvisState`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointCommand:
    """One joint-impedance command: tau = effort + K (position - q) + D (velocity - qdot)."""

    positions: FloatArray  # (23,) rad, in actuated_joint_names() order
    velocities: FloatArray  # (23,) rad/s
    efforts: FloatArray  # (23,) N m feedforward


@dataclass(frozen=True)
class PelvisState:
    """What the pelvis IMU gives: orientation and angular velocity (world axes)."""

    rotation: FloatArray  # (3, 3)
    angular_velocity: FloatArray  # (3,) rad/s

    @property
    def tilt_rad(self) -> float:
        """Angle between the pelvis's z axis and the vertical."""
        return float(np.arccos(np.clip(self.rotation[2, 2], -1.0, 1.0)))

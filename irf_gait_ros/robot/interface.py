"""What the robot's hardware takes and gives, as plain values (no ROS, no simulator).

The controller sends a :class:`JointCommand` every control cycle; the hardware (or the simulator
standing in for it) runs each joint's impedance servo on it. The pelvis IMU gives a
:class:`PelvisState`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
CONTACT_FZ_N = 10.0  # an F/T normal force below this (N): the foot carries no load worth a CoP


class JointCommand(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """One joint-impedance command: tau = effort + K (position - q) + D (velocity - qdot)."""

    positions: FloatArray  # (23,) rad, in actuated_joint_names() order
    velocities: FloatArray  # (23,) rad/s
    efforts: FloatArray  # (23,) N m feedforward


@dataclass(frozen=True)
class CommandPreview:
    """The plan's next joint commands, stamped: what the hardware plays by its own clock while no
    newer command comes (ros2_control's joint_trajectory_controller does so with its trajectory).

    ``times_s`` (increasing, s, the robot's clock) of each command; the first is the cycle's own
    command, the others its plan ahead (feedforward only: no measurement reaches them)."""

    times_s: tuple[float, ...]
    commands: tuple[JointCommand, ...]

    @property
    def horizon_s(self) -> float:
        """How far the preview reaches past its first command (s)."""
        return self.times_s[-1] - self.times_s[0]

    def command_at(self, t_s: float) -> JointCommand:
        """The command of time ``t_s``: linear between the points (positions, velocities and
        efforts alike), the first before the first point, the last held past the end."""
        times = self.times_s
        if t_s <= times[0]:
            return self.commands[0]
        for i in range(1, len(times)):
            if t_s <= times[i]:
                w = (t_s - times[i - 1]) / (times[i] - times[i - 1])
                a, b = self.commands[i - 1], self.commands[i]
                return JointCommand(
                    a.positions + w * (b.positions - a.positions),
                    a.velocities + w * (b.velocities - a.velocities),
                    a.efforts + w * (b.efforts - a.efforts),
                )
        return self.commands[-1]


@dataclass(frozen=True)
class PelvisState:
    """What the pelvis IMU gives: orientation and angular velocity (world axes)."""

    rotation: FloatArray  # (3, 3)
    angular_velocity: FloatArray  # (3,) rad/s

    @property
    def tilt_rad(self) -> float:
        """Angle between the pelvis's z axis and the vertical."""
        return float(np.arccos(np.clip(self.rotation[2, 2], -1.0, 1.0)))


@dataclass(frozen=True)
class ImuReading:
    """The pelvis IMU: attitude (its filter's output), body-frame rate and specific force."""

    orientation: FloatArray  # (3, 3) world <- pelvis
    angular_velocity: FloatArray  # (3,) rad/s, pelvis axes
    linear_acceleration: FloatArray  # (3,) m/s^2, pelvis axes: acceleration minus gravity

    def pelvis_state(self) -> PelvisState:
        return PelvisState(self.orientation, self.orientation @ self.angular_velocity)


@dataclass(frozen=True)
class SensorReadings:
    """Everything the robot's hardware measures in one control cycle, and nothing else."""

    t: float  # s
    joint_positions: FloatArray  # (23,) rad, encoders, in actuated_joint_names() order
    joint_velocities: FloatArray  # (23,) rad/s
    joint_efforts: FloatArray  # (23,) N m
    imu: ImuReading
    foot_wrenches: dict[str, FloatArray]  # side -> ankle F/T [f, m] in the sole frame, about its centre

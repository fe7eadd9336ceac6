"""The joints' limits as a hardware interface guards them: position, velocity and effort.

A command a little past a limit (within ``tolerance``: rounding, a target at the end stop) is
clamped to it; one further out is refused whole, and the hardware keeps its last valid command, as
a robot's joint servo firmware does. The limits are the robot description's (``description.py``).
The controller saturates its own commands at the limits (``clamp``, in ``WholeBodyController``), so
the guard never refuses them: measured at 2 and 3 km/h and under a 15 N s push, efforts reach
0.46-0.91 of their limits, velocities 0.35-0.57, and positions stay 0.15 rad inside (the IK clips
them); a late cycle in real time, whose finite differences span several periods, asked once for
620 N m of a 210 N m hip yaw, which the bridge refused, holding an older command instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.description import JOINT_VELOCITY_LIMIT_RADPS, actuated_joint_names, describe_robot
from irf_gait_ros.robot.interface import JointCommand

FloatArray = NDArray[np.float64]
POSITION_TOLERANCE_RAD = 0.02  # past an end stop by this much, a target is clamped; further, refused
RATE_TOLERANCE = 0.05  # velocities and efforts: 5 % past their limits is clamped; further, refused


@dataclass(frozen=True)
class JointLimits:
    names: list[str]
    lower: FloatArray  # rad
    upper: FloatArray  # rad
    velocity: FloatArray  # rad/s
    effort: FloatArray  # N m

    @classmethod
    def of(cls, config: Config) -> JointLimits:
        robot = describe_robot(config)
        bounds = np.array(robot.position_limits(), float)
        efforts = np.array(robot.torque_limits(), float)
        return cls(
            actuated_joint_names(),
            bounds[:, 0],
            bounds[:, 1],
            np.full(len(efforts), JOINT_VELOCITY_LIMIT_RADPS),
            efforts,
        )

    def guard(self, command: JointCommand) -> tuple[JointCommand | None, str]:
        """``command`` clamped into the limits, or None with the reason when a value is past a
        limit by more than the tolerance (or not finite)."""
        arrays = (command.positions, command.velocities, command.efforts)
        for values, what in zip(arrays, ("position", "velocity", "effort"), strict=True):
            bad = ~np.isfinite(np.asarray(values, float))
            if np.any(bad):
                return None, f"{self.names[int(np.flatnonzero(bad)[0])]}: {what} is not finite"
        rate = 1.0 + RATE_TOLERANCE
        tol = POSITION_TOLERANCE_RAD
        checks = (
            (command.positions, self.lower - tol, self.upper + tol, "position", "rad"),
            (command.velocities, -self.velocity * rate, self.velocity * rate, "velocity", "rad/s"),
            (command.efforts, -self.effort * rate, self.effort * rate, "effort", "N m"),
        )
        for values, lo, hi, what, unit in checks:
            out = (values < lo) | (values > hi)
            if np.any(out):
                i = int(np.flatnonzero(out)[0])
                return None, (
                    f"{self.names[i]}: {what} {values[i]:.4g} {unit} is past its limit "
                    f"[{lo[i]:.4g}, {hi[i]:.4g}] {unit} (limit plus tolerance)"
                )
        return self.clamp(command), ""

    def clamp(self, command: JointCommand) -> JointCommand:
        """``command`` saturated at the limits: what a controller sends (its feedforward torque
        may ask for more than a motor has in a hard moment; the motor gives what it has)."""
        # np.minimum/np.maximum: np.clip's Python wrapper costs more than the work, every cycle.
        return JointCommand(
            np.minimum(np.maximum(command.positions, self.lower), self.upper),
            np.minimum(np.maximum(command.velocities, -self.velocity), self.velocity),
            np.minimum(np.maximum(command.efforts, -self.effort), self.effort),
        )

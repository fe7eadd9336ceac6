"""Gait setpoints to joint targets: whole-body IK plus the double-support leg compliance.

Shared by the in-process closed loop (`irf-gait sim`) and the planner node, so that both drive the
robot the same way.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.kinematics import IkResult, WholeBodyIk
from sim_bridge.robot_model import SIDES, actuated_joint_names, build_urdf, foot_link
from sim_bridge.stabilizer import ForceDifferenceControl

FloatArray = NDArray[np.float64]

# Standing posture the IK starts from: knees bent (the COM height needs it), arms slightly out.
NOMINAL_POSTURE = {
    "left_hip_pitch": -0.3,
    "right_hip_pitch": -0.3,
    "left_knee": 0.6,
    "right_knee": 0.6,
    "left_ankle_pitch": -0.3,
    "right_ankle_pitch": -0.3,
    "left_shoulder_roll": 0.15,
    "right_shoulder_roll": -0.15,
    "left_elbow": -0.4,
    "right_elbow": -0.4,
}


def make_ik(config: Config) -> WholeBodyIk:
    """The IK of the generated robot, starting near the standing posture."""
    soles = {s: (foot_link(s), config.sim.ankle_height_m) for s in SIDES}
    ik = WholeBodyIk(build_urdf(config), actuated_joint_names(), soles, NOMINAL_POSTURE)
    ik.q[2] = config.robot.com_height_m - 0.05
    return ik


class JointCommander:
    """COM, torso yaw and sole targets -> the 23 joint angles, every control cycle."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.ik = make_ik(config)
        sim = config.sim
        self.compliance = ForceDifferenceControl(
            sim.force_difference_gain_m_per_ns,
            sim.force_difference_time_constant_s,
            sim.force_difference_limit_m,
            config.mpc.control_period_s,
        )
        self.joint_names = actuated_joint_names()
        self._last_com_vel: FloatArray | None = None
        self.tilt_cmd = np.zeros(2)
        self.swing_lift = {s: 0.0 for s in SIDES}

    def stand(self, com: FloatArray, yaw: float, soles: dict[str, tuple[FloatArray, float]]) -> IkResult:
        """A converged solve (for the initial placement and standstills)."""
        result = self.ik.solve(np.asarray(com, float), yaw, soles, max_iterations=100)
        self._last_com_vel = None
        return result

    def command(
        self,
        com: FloatArray,
        com_vel: FloatArray,
        yaw: float,
        soles: dict[str, tuple[FloatArray, float]],
        fz: dict[str, float] | None = None,
        tilt: tuple[float, float] | None = None,
        soles_measured: dict[str, FloatArray] | None = None,
    ) -> IkResult:
        """Joint targets for one cycle.

        ``fz`` (measured vertical sole forces, N) enables the double-support compliance; ``tilt`` (the
        measured pelvis roll and pitch, rad) the attitude correction: the stance leg's compliance
        tilts the body under load, which would put the swing foot millimetres off its plan, so the
        pelvis target is counter-tilted by an integrator until the measured tilt is back to zero.
        """
        com = np.asarray(com, float)
        com_vel = np.asarray(com_vel, float)[:2]
        if fz is not None:
            dt = self.config.mpc.control_period_s
            acc = np.zeros(2) if self._last_com_vel is None else (com_vel - self._last_com_vel) / dt
            needed = com[:2] - acc / self.config.robot.omega**2  # the ZMP this COM motion needs
            (left, yaw_l), (right, yaw_r) = soles["left"], soles["right"]
            both = left[2] <= 1e-4 and right[2] <= 1e-4
            dz = self.compliance.update(needed, left, right, fz["left"], fz["right"], both)
            lift = np.array([0.0, 0.0, dz / 2])
            soles = {"left": (left + lift, yaw_l), "right": (right - lift, yaw_r)}
        self._last_com_vel = com_vel
        if tilt is not None:
            gain = self.config.sim.attitude_gain_per_s
            self.tilt_cmd = np.clip(
                self.tilt_cmd - gain * self.config.mpc.control_period_s * np.asarray(tilt), -0.1, 0.1
            )
        if soles_measured is not None:
            # A swinging leg droops under its own weight with position control; lift its target by
            # the measured shortfall (integrated), so it lands when the plan says. Reset on the ground.
            gain = self.config.sim.attitude_gain_per_s * self.config.mpc.control_period_s
            adjusted = {}
            for side, (target, y) in soles.items():
                if target[2] > 1e-4:
                    error = target[2] - float(soles_measured[side][2])
                    self.swing_lift[side] = float(np.clip(self.swing_lift[side] + gain * error, 0.0, 0.02))
                else:
                    self.swing_lift[side] = 0.0
                adjusted[side] = (target + np.array([0.0, 0.0, self.swing_lift[side]]), y)
            soles = adjusted
        return self.ik.solve(com, yaw, soles, max_iterations=4, tilt=tuple(self.tilt_cmd))

"""The robot's default standstill: one IK solve serves the simulator's default posture and the
controller's first standing command, and it is the walk session's standstill."""

import numpy as np

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.planning.session import WalkSession
from irf_gait_ros.robot.kinematics import make_ik, standing_command, standing_targets

CONFIG = load_config()


def test_the_default_posture_is_the_controllers_standing_command() -> None:
    """The hardware's default hold (the simulator's standby) is the controller's first command:
    the same angles, no velocity, the same static torques."""
    hold = standing_command(CONFIG)
    command = GaitController(CONFIG).standing_command().joints
    for mine, theirs in zip(
        (hold.positions, hold.velocities, hold.efforts),
        (command.positions, command.velocities, command.efforts),
        strict=True,
    ):
        assert np.array_equal(mine, theirs)
    assert np.abs(hold.efforts).max() > 5.0  # it carries the weight: N m at the knees and ankles


def test_the_default_standstill_is_the_sessions() -> None:
    com, yaw, soles = standing_targets(CONFIG)
    standing = WalkSession(CONFIG).standing()
    assert np.array_equal(standing.com, com) and standing.yaw == yaw
    for side, (position, sole_yaw) in soles.items():
        assert np.array_equal(standing.soles[side][0], position) and standing.soles[side][1] == sole_yaw


def test_the_default_posture_reaches_its_targets() -> None:
    com, yaw, soles = standing_targets(CONFIG)
    result = make_ik(CONFIG).solve(com, yaw, soles, max_iterations=100)
    assert result.position_error_m < 1e-6 and result.orientation_error_rad < 1e-6
    assert np.array_equal(result.joints, standing_command(CONFIG).positions)

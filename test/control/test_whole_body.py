"""The whole-body command: saturated at the joints' limits, so the hardware never refuses it."""

import numpy as np

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.planning.session import command_request
from irf_gait_ros.robot.interface import PelvisState
from irf_gait_ros.robot.limits import JointLimits

CONFIG = load_config()


def test_a_command_asking_past_the_motors_is_saturated_at_the_limits() -> None:
    controller = GaitController(CONFIG)
    controller.request(command_request(CONFIG, 4, 0.33, 0.6, 0.67, -1))
    for _ in range(200):  # into the first single support
        prepared = controller.prepare()
    limits = JointLimits.of(CONFIG)
    # A pelvis tilted 0.5 rad, spinning, and a 3 kN stabilizer force: far more than the motors have.
    tilted = PelvisState(
        np.array([[1.0, 0.0, 0.0], [0.0, 0.878, -0.479], [0.0, 0.479, 0.878]]), np.full(3, 8.0)
    )
    command = controller.whole_body.finish(
        prepared.pending, tilted, np.array([2.0, 2.0, 0.0]), np.array([3e3, -3e3])
    )
    efforts = command.joints.efforts
    assert np.any(np.isclose(np.abs(efforts), limits.effort))  # it did ask for more: saturated
    assert np.all(np.abs(efforts) <= limits.effort + 1e-12)
    assert np.all(np.abs(command.joints.velocities) <= limits.velocity + 1e-12)
    assert np.all((command.joints.positions >= limits.lower) & (command.joints.positions <= limits.upper))
    guarded, reason = limits.guard(command.joints)
    assert guarded is not None and reason == ""

"""The DCM stabilizer: k_p feedback on the planned ZMP, clipped into the soles, split between the feet."""

import dataclasses

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.stabilizer import DcmStabilizer, dcm

CONFIG = load_config()
SOLES = {"left": (np.array([0.0, 0.075, 0.0]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}


def _stabilizer(**control) -> DcmStabilizer:
    return DcmStabilizer(dataclasses.replace(CONFIG, control=dataclasses.replace(CONFIG.control, **control)))


def test_dcm_is_com_plus_velocity_over_omega() -> None:
    omega = CONFIG.robot.omega
    assert np.allclose(dcm(np.array([0.1, 0.2, 0.8]), np.array([omega, -omega, 0.0]), omega), [1.1, -0.8])


def test_the_commanded_zmp_moves_by_kp_times_the_dcm_error_and_the_force_realizes_it() -> None:
    stabilizer = _stabilizer(dcm_gain=2.0)
    plan = np.array([0.0, 0.075])  # on the left sole's centre, left stance
    out = stabilizer.update(plan, np.zeros(2), np.array([0.01, -0.005]), SOLES, "left")
    assert np.allclose(out.dcm_error, [0.01, -0.005])
    assert np.allclose(out.zmp_cmd, plan + 2.0 * np.array([0.01, -0.005]))
    assert not out.clipped and out.shares == {"left": 1.0, "right": 0.0}
    robot = CONFIG.robot
    assert np.allclose(out.force, -robot.mass_kg * robot.omega**2 * (out.zmp_cmd - plan))  # Eq 5


def test_the_commanded_zmp_is_clipped_into_the_stance_sole() -> None:
    stabilizer = _stabilizer(dcm_gain=2.0, stabilizer_sole_margin_m=0.01)
    out = stabilizer.update(np.array([0.0, 0.075]), np.zeros(2), np.array([0.5, 0.5]), SOLES, "left")
    half_length = CONFIG.robot.foot_length_m / 2 - 0.01
    half_width = CONFIG.robot.foot_width_m / 2 - 0.01
    assert out.clipped
    assert out.zmp_cmd == pytest.approx([half_length, 0.075 + half_width])


def test_in_double_support_the_command_is_shared_by_where_it_falls_between_the_soles() -> None:
    stabilizer = _stabilizer(dcm_gain=2.0)
    out = stabilizer.update(np.zeros(2), np.zeros(2), np.array([0.0, -0.02]), SOLES, None)
    assert out.zmp_cmd == pytest.approx([0.0, -0.04])
    assert out.shares["right"] == pytest.approx(0.5 + 0.04 / 0.15)
    assert set(out.cops) == {"left", "right"}


def test_off_it_commands_the_plan_and_no_force() -> None:
    stabilizer = _stabilizer(stabilizer=False)
    out = stabilizer.update(np.array([0.0, 0.075]), np.zeros(2), np.array([0.02, 0.0]), SOLES, "left")
    assert np.allclose(out.zmp_cmd, [0.0, 0.075]) and np.allclose(out.force, 0.0)
    assert np.allclose(out.dcm_error, [0.02, 0.0])  # still measured, for the record


def test_foot_damping_moves_the_stance_ankle_toward_the_commanded_cop() -> None:
    """A CoP wanted ahead of and left of the measured one: the stance ankle pitches toes-down (+)
    and rolls to the left (-); without an error the offset leaks back."""
    from irf_gait_ros.control.whole_body import WholeBodyController

    config = dataclasses.replace(
        CONFIG, control=dataclasses.replace(CONFIG.control, foot_damping_rad_per_nms=0.025)
    )
    controller = WholeBodyController(config)
    stand = controller.stand(np.array([0.0, 0.0, CONFIG.robot.com_height_m]), 0.0, SOLES)
    pitch, roll = controller.ankle_joints["left"]
    for _ in range(10):
        command = controller._foot_damping(stand, {"left": (np.array([0.02, 0.01]), 490.0)})
    moved = command.joints.positions - stand.joints.positions
    assert moved[pitch] > 0.0 and moved[roll] < 0.0
    assert np.count_nonzero(moved) == 2
    for _ in range(200):
        command = controller.release(stand)
    assert np.allclose(command.joints.positions, stand.joints.positions, atol=1e-6)

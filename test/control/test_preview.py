"""The command preview (control/preview.py): the plan's commands ahead, made from the MPC's horizon
as the cycle makes its own, agree with the commands the later cycles do send, far better than the
held command does; standing, it is the command alone."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController, Measurement
from irf_gait_ros.planning.session import command_request

CONFIG = load_config()
DT = CONFIG.mpc.control_period_s


@pytest.mark.parametrize(("radius_m", "direction"), [(0.67, -1), (1.06, 1), (math.inf, 1)])
def test_the_preview_foretells_the_later_commands(radius_m: float, direction: int) -> None:
    controller = GaitController(CONFIG)
    controller.request(command_request(CONFIG, 6, 0.33, 0.6, radius_m, direction))
    commands, previews = [], []
    for _ in range(900):  # 3.6 s: start, single and double supports of three steps
        cycle = controller.cycle(Measurement())
        commands.append(cycle.command.joints.positions)
        previews.append(controller.preview(cycle))
    horizon = CONFIG.control.preview_horizon_s
    assert all(p.horizon_s >= min(horizon, 0.06) - 1e-9 for p in previews[10:])
    worst_preview = worst_hold = 0.0
    for ahead in (5, 10, 15, 25):  # 20-100 ms ahead
        for i in range(100, len(commands) - ahead):
            later = commands[i + ahead]
            worst_preview = max(
                worst_preview, np.abs(previews[i].command_at(ahead * DT).positions - later).max()
            )
            worst_hold = max(worst_hold, np.abs(commands[i] - later).max())
    # rad, up to 100 ms ahead. Measured at r 0.67 m: p50 0.004, p99 0.016, max 0.020 (the swing
    # knee between two points 40 ms apart: linear where the swing curves); the held command's max
    # is 0.25 rad 60 ms on and 0.39 rad 100 ms on.
    assert worst_preview < 0.025, worst_preview
    assert worst_hold > 10 * worst_preview, (worst_hold, worst_preview)


def test_standing_the_preview_is_the_command_alone() -> None:
    controller = GaitController(CONFIG)
    cycle = controller.cycle(Measurement())
    preview = controller.preview(cycle)
    assert preview.times_s == (0.0,) and preview.command_at(0.5) is cycle.command.joints

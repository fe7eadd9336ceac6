"""The evaluation push (tools/disturbances.py): when in a step it starts, and its force."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.footsteps import SUPPORT_DOUBLE, plan_footsteps
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.disturbances import PUSH_PHASES, Push

CONFIG = load_config()


@pytest.mark.parametrize(("radius", "step_time"), [(0.67, 0.6), (math.inf, 1.2), (1.06, 0.8)])
def test_a_push_lies_in_its_steps_single_support_at_each_phase(radius: float, step_time: float):
    request = WalkRequest.from_defaults(CONFIG.gait, steps=8, radius_m=radius, step_duration_s=step_time)
    footsteps = plan_footsteps(request, CONFIG)
    swing = footsteps.swings[3]
    starts = {}
    for phase in PUSH_PHASES:
        push = Push(20.0, "backward", 4, 0.1, phase)
        force, t_start = push.timing(footsteps)
        starts[phase] = t_start
        assert np.linalg.norm(force) == pytest.approx(200.0)  # 20 N s over 0.1 s
        # the whole push within the single support (the lift-off and touch-down instants themselves
        # count as double support)
        inside = np.arange(footsteps.index(t_start) + 1, footsteps.index(t_start + push.duration_s))
        assert np.all(footsteps.support[inside] != SUPPORT_DOUBLE)
        assert push.as_dict(t_start)["phase"] == phase
    assert starts["start"] == swing.t_start
    assert starts["middle"] == pytest.approx(0.5 * (swing.t_start + swing.t_end))
    assert starts["end"] + 0.1 == pytest.approx(swing.t_end)  # it ends at the touch-down
    assert starts["start"] < starts["middle"] < starts["end"]


def test_an_unknown_phase_is_refused_with_its_choices():
    footsteps = plan_footsteps(WalkRequest.from_defaults(CONFIG.gait, steps=6), CONFIG)
    with pytest.raises(IrfGaitError, match="--push-phase takes start, middle, end"):
        Push(10.0, "left", 4, 0.1, "late").timing(footsteps)

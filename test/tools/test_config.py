"""Config loading: Table 1 values, validation messages."""

import math
import re
import shutil
from pathlib import Path

import pytest
import yaml

from irf_gait_ros.config import default_config_dir, load_config
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.planning.request import WalkRequest


def test_table1_values() -> None:
    config = load_config()
    robot = config.robot
    assert robot.dof == 23
    assert robot.mass_kg == 50.0
    assert robot.height_m == 1.65
    assert (robot.foot_length_m, robot.foot_width_m, robot.hip_width_m) == (0.24, 0.14, 0.15)
    assert robot.omega == pytest.approx(math.sqrt(9.81 / robot.com_height_m))
    assert config.mpc.control_period_s == 0.004
    # The horizon covers at least 1.2 s: one control period plus coarse samples.
    mpc = config.mpc
    assert mpc.control_period_s + (mpc.horizon_samples - 1) * mpc.horizon_sample_s >= 1.2 - 1e-9


def _copy_with(tmp_path: Path, section: str, key: str, value: object) -> Path:
    for f in default_config_dir().glob("*.yaml"):
        shutil.copy(f, tmp_path / f.name)
    path = tmp_path / f"{section}.yaml"
    data = yaml.safe_load(path.read_text())
    data[section][key] = value
    path.write_text(yaml.safe_dump(data))
    return tmp_path


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        ("robot", "mass_kg", -3.0, "robot.mass_kg must be > 0.0 kg, got -3.0"),
        ("robot", "com_height_m", "tall", "robot.com_height_m must be a number, got 'tall'"),
        ("gait", "model", "bogus", "gait.model must be one of irf, irf_full, lip, world, got 'bogus'"),
        ("gait", "steps", 2.5, "gait.steps must be a whole number, got 2.5"),
        ("mpc", "horizon_s", float("nan"), "mpc.horizon_s must be a number, got NaN"),
        ("mpc", "extra_knob", 1, "mpc: unknown setting(s) extra_knob"),
    ],
)
def test_bad_value_rejected_with_clear_message(tmp_path, section, key, value, message) -> None:
    folder = _copy_with(tmp_path, section, key, value)
    with pytest.raises(ConfigError) as info:
        load_config(folder)
    assert str(info.value) == message


def test_missing_file_and_bad_override(tmp_path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path)
    config = load_config()
    assert WalkRequest.from_defaults(config.gait, radius_m=float("inf")).curvature == 0.0
    left = WalkRequest.from_defaults(config.gait, direction="left", radius_m=2.0)
    assert left.curvature == pytest.approx(0.5)
    assert WalkRequest.from_defaults(config.gait, radius_m=0.0).curvature == 0.0  # 0 = straight
    with pytest.raises(ConfigError, match=re.escape("gait.step_duration_s must be >= 0.2 s, got -1")):
        WalkRequest.from_defaults(config.gait, step_duration_s=-1)
    with pytest.raises(ConfigError, match=re.escape("gait.radius_m must be > 0.0 m")):
        WalkRequest.from_defaults(config.gait, radius_m=-1.0)

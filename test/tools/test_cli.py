"""`irf-gait`: JSON per the contract, one-line errors on bad arguments."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from irf_gait_ros.tools.cli import main

BIN = Path(sys.executable).parent / "irf-gait"


def test_plan_writes_the_contract_json_and_figures(tmp_path: Path, capsys) -> None:
    out = tmp_path / "new" / "plan"
    args = ["--radius", "0.67", "--direction", "left", "--step-length", "0.33", "--step-time", "0.6"]
    rc = main(["plan", *args, "--steps", "6", "--out", str(out)])
    assert rc == 0
    assert str(out / "plan.json") in capsys.readouterr().out
    data = json.loads((out / "plan.json").read_text())
    s = data["summary"]
    for key in ("model", "radius_m", "speed_kmh", "com_height_m", "com_shift_mean_m", "com_shift_max_m",
                "dzmp_mean_m", "dzmp_max_m"):  # fmt: skip
        assert key in s
    assert s["model"] == "irf" and s["radius_m"] == 0.67 and s["speed_kmh"] == pytest.approx(1.98)
    assert 0.02 < s["com_shift_mean_m"] < 0.05  # towards the centre: positive
    n = len(data["t"])
    for key in ("com", "com_vel", "zmp", "com_irf", "zmp_irf", "dzmp", "alpha", "support"):
        assert len(data[key]) == n, key
    assert set(data["support"]) == {"double", "left", "right"}
    assert data["foot_size"] == [0.24, 0.14]
    assert len(data["footsteps"]) == 8 and {"side", "x", "y", "yaw", "t_start", "t_end"} <= set(
        data["footsteps"][0]
    )
    for fig in ("fig11_zmp_footprints", "fig12_com_world", "fig13_com_irf", "fig14_dzmp", "fig15_hip_yaw"):
        assert (out / f"{fig}.png").stat().st_size > 10_000


def test_straight_plan_has_no_shift(tmp_path: Path) -> None:
    assert main(["plan", "--radius", "inf", "--steps", "4", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "plan.json").read_text())["summary"]
    assert s["radius_m"] is None and s["dzmp_max_m"] == 0.0
    assert abs(s["com_shift_max_m"]) < 1e-9  # irf = lip when straight (up to the solver's rounding)


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["--radius", "nan"], "gait.radius_m must be a number, got NaN"),
        (["--step-time", "-1"], "gait.step_duration_s must be >= 0.2 s, got -1"),
        (["--radius", "0.01"], "radius 0.01 m is too tight for the feet"),
        (["--step-length", "inf"], "gait.step_length_m must be finite"),
        (["--steps", "0"], "gait.steps must be >= 1"),
        (["--model", "bogus"], "invalid choice: 'bogus'"),
        (["--steps", "many"], "invalid float value: 'many'"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(tmp_path: Path, args, reason) -> None:
    proc = subprocess.run([str(BIN), "plan", *args, "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and reason in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_bench_times_the_three_models_on_one_walk(tmp_path: Path) -> None:
    assert main(["bench", "--steps", "3", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "bench.json").read_text())
    for model in ("irf", "lip", "world"):
        for key in ("mpc_solve_ms", "cycle_ms"):
            stats = data[model][key]
            assert 0 < stats["p50"] <= stats["p99"] <= stats["max"]
    assert data["cycles"] > 500 and data["horizon_s"] >= 1.2


def test_sim_window_without_a_display_is_a_one_line_error(tmp_path: Path) -> None:
    """PyBullet ends its process on a failed GUI connection; the CLI says why instead."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    args = [str(BIN), "sim", "--gui", "--steps", "1", "--out", str(tmp_path)]
    proc = subprocess.run(args, capture_output=True, text=True, env=env)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if "error" in line]
    assert lines == [
        "irf-gait sim: error: the PyBullet window (--gui) needs a display, and DISPLAY is not set"
    ]
    assert "Traceback" not in proc.stderr

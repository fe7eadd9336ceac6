"""`irf-gait`: JSON per the contract, one-line errors on bad arguments."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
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


def _lip_residual(data: dict, with_legs: bool) -> float:
    """RMS (m/s^2) of the LIP's law c'' = omega^2 (c - p - d) along a straight plan, read from
    plan.json alone: ``d`` its ``leg_zmp_shift``, ``p`` its ``zmp`` (held over each period)."""
    from irf_gait_ros.config import load_config

    omega = load_config().robot.omega
    c, v, p, d = (np.array(data[k])[:, :2] for k in ("com", "com_vel", "zmp", "leg_zmp_shift"))
    acc = np.diff(v, axis=0) / data["dt"]
    pivot = p[:-1] + (d[:-1] if with_legs else 0.0)
    residual = acc - omega**2 * (0.5 * (c[:-1] + c[1:]) - pivot)
    return float(np.sqrt(np.mean(residual**2)))


def test_plan_json_gives_the_legs_shift_its_zmp_includes(tmp_path: Path) -> None:
    walks = {}
    for legs in ("on", "off"):
        out = tmp_path / legs
        assert (
            main(["plan", "--radius", "inf", "--steps", "6", "--leg-momentum", legs, "--out", str(out)]) == 0
        )
        walks[legs] = json.loads((out / "plan.json").read_text())
    on, off = walks["on"], walks["off"]
    assert len(on["leg_zmp_shift"]) == len(on["t"])
    assert np.abs(off["leg_zmp_shift"]).max() == 0.0
    assert 0.03 < np.abs(on["leg_zmp_shift"]).max() < 0.3  # the legs' swing: cm, not mm or m
    # The plan's physics checks from the JSON: with the legs' shift the law holds to rounding and
    # the ZMP's hold over each period; without it, it misses by the shift itself.
    assert _lip_residual(on, with_legs=True) < 0.05
    assert _lip_residual(off, with_legs=True) < 0.05
    assert _lip_residual(on, with_legs=False) > 10 * _lip_residual(on, with_legs=True)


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


def _unreadable(tmp_path: Path, kind: str) -> Path:
    """An input file a user may hand over by mistake: binary, another encoding, a folder, hidden."""
    path = tmp_path / f"{kind}.csv"
    if kind == "binary":
        path.write_bytes(np.random.default_rng(3).bytes(3000))
    elif kind == "latin-1":
        path.write_bytes("x,y # d\xe9part\n0,0\n1,0\n".encode("latin-1"))
    elif kind == "folder":
        path.mkdir()
    elif kind == "missing":
        pass
    return path


@pytest.mark.parametrize(
    ("kind", "reason"),
    [
        ("binary", "not a UTF-8 text file"),
        ("latin-1", "not a UTF-8 text file"),
        ("folder", "is a folder, not a file"),
        ("missing", "no such file"),
    ],
)
@pytest.mark.parametrize("command", ["plan", "sim"])
def test_an_unreadable_path_file_is_a_one_line_error(
    tmp_path: Path, command: str, kind: str, reason: str
) -> None:
    path = _unreadable(tmp_path, kind)
    args = [str(BIN), command, "--path", str(path), "--out", str(tmp_path / "out")]
    proc = subprocess.run(args, capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and f"--path {path}: {reason}" in proc.stderr, proc.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a file whatever its permissions")
def test_a_path_file_without_read_permission_is_a_one_line_error(tmp_path: Path) -> None:
    path = tmp_path / "hidden.csv"
    path.write_text("0,0\n1,0\n")
    path.chmod(0)
    proc = subprocess.run(
        [str(BIN), "plan", "--path", str(path), "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "not readable (permission denied)" in proc.stderr, proc.stderr


def test_an_unreadable_config_file_is_a_one_line_error(tmp_path: Path) -> None:
    config = tmp_path / "config"
    shutil.copytree(Path(__file__).resolve().parents[2] / "config", config)
    (config / "gait.yaml").write_bytes(b"\xff\xfe\x00gait:\n")
    env = {**os.environ, "IRF_GAIT_CONFIG_DIR": str(config)}
    proc = subprocess.run(
        [str(BIN), "plan", "--out", str(tmp_path / "out")], capture_output=True, text=True, env=env
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "gait.yaml: not a UTF-8 text file" in proc.stderr, proc.stderr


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


def test_sim_writes_the_closed_loop_fields_and_figures(tmp_path: Path) -> None:
    """`irf-gait sim` with a push: the contract's summary fields and arrays, and the figures."""
    args = [
        "--steps",
        "3",
        "--model",
        "lip",
        "--push-impulse",
        "5",
        "--push-dir",
        "forward",
        "--push-step",
        "2",
    ]
    assert main(["sim", *args, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "sim.json").read_text())
    s = data["summary"]
    for key in ("dcm_err_rms_m", "zmp_cmd_err_rms_m", "stabilizer_effort_rms_m", "estimator_com_err_rms_m",
                "estimator_com_vel_err_rms_mps", "step_length_used_m"):  # fmt: skip
        assert isinstance(s[key], float) and s[key] >= 0.0, key
    assert s["push"]["impulse_ns"] == 5.0 and s["push"]["direction"] == "forward" and s["push"]["step"] == 2
    assert s["stabilizer"] and s["estimator"]
    n = len(data["t"])
    for key in ("zmp_cmd", "com_est", "com_vel_est", "com_vel", "zmp_ref_irf", "zmp_meas_irf"):
        assert len(data[key]) == n, key
    for fig in ("fig18_19_zmp_tracking", "sim_dcm_estimator", "sim_phase_errors"):
        assert (tmp_path / f"{fig}.png").stat().st_size > 10_000


def test_sim_open_loop_is_the_papers_experiment(tmp_path: Path) -> None:
    """`--stabilizer off --estimator off`: the commanded ZMP is the plan and the controller sees
    the simulator's truth."""
    assert main(["sim", "--steps", "2", "--model", "lip", "--stabilizer", "off", "--estimator", "off",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    data = json.loads((tmp_path / "sim.json").read_text())
    assert data["summary"]["stabilizer_effort_rms_m"] < 1e-9
    assert not data["summary"]["stabilizer"] and not data["summary"]["estimator"]
    assert all(v is None for v in data["com_est"])


def test_push_bisects_and_writes_its_table(tmp_path: Path, capsys) -> None:
    args = ["--steps", "3", "--radius", "inf", "--directions", "backward", "--max-impulse", "30",
            "--tolerance", "10", "--push-step", "2", "--push-phase", "end"]  # fmt: skip
    assert main(["push", *args, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "push.json").read_text())
    assert all(r["push_phase"] == "end" and r["step_adjustment"] is False for r in data["rows"])
    assert "ending at the end of step 2's single support" in (tmp_path / "push.md").read_text()
    assert {(r["stabilizer"], r["push_direction"]) for r in data["rows"]} == {
        (True, "backward"),
        (False, "backward"),
    }
    for row in data["rows"]:
        assert 0.0 <= row["max_survived_ns"] <= 30.0 and row["runs"][0] == [0.0, True]
    assert "| walk (r inf m) | on |" in (tmp_path / "push.md").read_text()
    assert (tmp_path / "push.png").stat().st_size > 5_000
    assert "stabilizer" in capsys.readouterr().out


def test_push_with_an_unknown_direction_is_a_one_line_error(tmp_path: Path) -> None:
    proc = subprocess.run(
        [str(BIN), "push", "--directions", "up", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--directions" in proc.stderr, (
        proc.stderr
    )


@pytest.mark.parametrize("command", ["sim", "demo"])
def test_a_bag_folder_that_exists_is_a_one_line_error(tmp_path: Path, command: str) -> None:
    (tmp_path / "bag").mkdir()
    args = [str(BIN), command, "--out", str(tmp_path / "out"), "--bag", str(tmp_path / "bag")]
    proc = subprocess.run(args, capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "already exists" in proc.stderr, proc.stderr


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["--command-hold-at", "nan"], "--command-hold-at must be a time >= 0 s of the walk"),
        (
            ["--command-hold-at", "3", "--command-hold-s", "0"],
            "--command-hold-s must be > 0 and at most 10 s",
        ),
        (["--command-hold-at", "3", "--preview", "maybe"], "invalid choice: 'maybe'"),
    ],
)
def test_bad_command_holds_give_one_line_and_exit_2(tmp_path: Path, args, reason) -> None:
    proc = subprocess.run([str(BIN), "sim", *args, "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and reason in proc.stderr, proc.stderr

"""`irf-gait envelope` on a tiny grid: the contract's fields per cell, the table and the heatmaps."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent / "irf-gait"
FIELDS = {
    "model", "radius_m", "step_time_s", "step_length_m", "speed_kmh", "fell", "steps_completed",
    "zmp_err_lateral_rms_m", "zmp_err_forward_rms_m", "torque_max_frac", "slip_max_m",
    "yaw_slip_max_rad", "friction_needed",
}  # fmt: skip


def test_envelope_cells_carry_the_contract_fields(tmp_path: Path) -> None:
    args = ["envelope", "--models", "irf", "--radii", "0.3,inf", "--step-times", "0.6", "--steps", "3"]
    proc = subprocess.run(
        [str(BIN), *args, "--out", str(tmp_path)], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "envelope.json").read_text())
    assert len(data["cells"]) == 2
    for cell in data["cells"]:
        assert set(cell) >= FIELDS and cell["fell"] is False and cell["steps_completed"] == 3
        assert 0.0 < cell["torque_max_frac"] <= 1.0 + 1e-9 and 0.0 <= cell["friction_needed"] < 2.0
        assert 0.0 <= cell["slip_max_m"] < 0.05
    tight = next(c for c in data["cells"] if c["radius_m"] == 0.3)
    assert tight["step_length_m"] == 0.21  # shortened: 0.7 rad of hip yaw per step at r 0.3 m
    assert (tmp_path / "envelope.md").is_file() and (tmp_path / "envelope_irf.png").is_file()
    assert "cells walked" in proc.stdout


def test_envelope_refuses_a_bad_grid_in_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [str(BIN), "envelope", "--models", "irf,bogus", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "unknown model 'bogus'" in proc.stderr
    assert "Traceback" not in proc.stderr

"""Campaigns on Dask (``tools/campaign.py``): the same cells from local processes and from a Dask
``LocalCluster``, a campaign that survives a killed worker, and one-line errors for where it cannot
run.

"The same cells": ``envelope.json`` identical, every figure to its last digit. That holds because
the MPC's solver runs in proxsuite's baseline build, whose answer does not depend on where its
buffers land in memory (``planning/qp_solver.py``); with the AVX-512 build two runs of one cell
in two processes differed at 1e-9 to 1e-7 relative."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.tools.campaign import CellRunner
from irf_gait_ros.tools.envelope import run_envelope

BIN = Path(sys.executable).parent / "irf-gait"
GRID = ["--models", "irf,lip", "--radii", "1.0,inf", "--step-times", "0.6,0.8", "--steps", "3"]


def _envelope(out: Path, *where: str) -> dict:
    proc = subprocess.run(
        [str(BIN), "envelope", *GRID, *where, "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((out / "envelope.json").read_text())


def test_the_envelope_is_the_same_from_local_processes_and_from_a_dask_cluster(tmp_path: Path) -> None:
    local = _envelope(tmp_path / "local")
    dask = _envelope(tmp_path / "dask", "--cluster", "local", "--jobs", "2")
    assert {k: v for k, v in local.items() if k != "cells"} == {k: v for k, v in dask.items() if k != "cells"}
    assert len(local["cells"]) == 8 and all(c["steps_completed"] == 3 for c in local["cells"])
    assert local["cells"] == dask["cells"]  # to the last digit: where a cell ran leaves no trace
    for name in ("envelope.md", "envelope_irf.png", "envelope_lip.png"):
        assert (tmp_path / "dask" / name).stat().st_size > 0


def test_a_campaign_finishes_every_cell_when_a_worker_is_killed(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    config = load_config()
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        pids = client.run(os.getpid)  # {worker address: its process}
        killed: list[int] = []

        def kill_a_busy_worker() -> None:
            """SIGKILL the worker running the first cell, mid-walk (the nanny starts a new one)."""
            deadline = time.monotonic() + 120.0
            while time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items() if keys and w in pids]
                if busy:
                    time.sleep(1.0)  # well into its cell's walk
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(pids[busy[0]])
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_a_busy_worker)
        killer.start()
        grid = (config, ("irf",), (1.0, math.inf), (0.6, 0.8), 0.33, 3)
        data = run_envelope(*grid, tmp_path / "dask", runner=CellRunner(scheduler=cluster.scheduler_address))
        killer.join()
    assert killed, "no worker was busy to kill"
    # The killed worker's cell was walked again from its start: the same cells as a campaign at home.
    assert data["cells"] == run_envelope(*grid, tmp_path / "local", runner=CellRunner(jobs=2))["cells"]
    cells = data["cells"]
    assert [(c["radius_m"], c["step_time_s"]) for c in cells] == [
        (1.0, 0.6),
        (1.0, 0.8),
        (None, 0.6),
        (None, 0.8),
    ]
    assert all(c["fell"] is False and c["steps_completed"] == 3 for c in cells), cells


def test_where_a_campaign_cannot_run_is_a_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not both"):
        CellRunner(scheduler="tcp://127.0.0.1:1", cluster="local")
    with pytest.raises(ConfigError, match="--jobs must be >= 1"):
        CellRunner(jobs=0, cluster="local")
    start = time.monotonic()
    proc = subprocess.run(
        [str(BIN), "envelope", *GRID, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "e")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in last, proc.stderr[-2000:]
    assert time.monotonic() - start < 60.0
    usage = subprocess.run([str(BIN), "push", "--help"], capture_output=True, text=True).stdout
    assert "--scheduler" in usage and "--cluster" in usage  # push runs on the same runner
    proc = subprocess.run(
        [
            str(BIN),
            "envelope",
            *GRID,
            "--cluster",
            "local",
            "--scheduler",
            "tcp://h:1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not allowed with" in proc.stderr

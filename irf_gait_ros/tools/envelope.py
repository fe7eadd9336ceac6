"""`irf-gait envelope`: what the robot can walk, over turning radius and speed, per planner model.

Each cell (model, radius, step time) is one closed-loop walk of ``steps`` steps in the simulator
(the defaults of ``irf-gait sim``: estimator, sensor noise and stabilizer on), run in parallel
processes, one physics process each, or on a Dask cluster (``campaign.CellRunner``). Per cell:

- ``fell``, ``steps_completed``; the ZMP errors (measured minus planned, IRF, RMS over the walk);
- ``torque_max_frac``: the largest joint torque the servos applied, as a fraction of that joint's
  limit (the robot description's);
- ``slip_max_m`` and ``yaw_slip_max_rad``: how far a stance foot moved over the floor while it
  carried load (ground truth: its sole centre and yaw from its load-bearing start, F/T normal force
  above ``LOADED_FZ_N``, the first ``SETTLE_S`` of each contact left out as the touch-down itself);
- ``friction_needed``: the largest ``|f_t| / f_z`` (ground's wrench) of a foot carrying at least
  ``FRICTION_LOAD_SHARE`` of the weight, which the floor's friction coefficient (``sim.friction``)
  must exceed for the foot not to slip (a lightly loaded foot at touch-down or lift-off slides
  by design and is left out).

A radius tighter than the hip yaw allows at ``step_length`` is walked with shortened steps
(``footsteps.fit_step_length``): the cell's ``step_length_m`` and ``speed_kmh`` are as walked.
Writes ``envelope.json``, a heatmap per model (``envelope_<model>.png``) and ``envelope.md``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from irf_gait_ros.config import Config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.robot.limits import JointLimits
from irf_gait_ros.tools.campaign import CellRunner
from irf_gait_ros.tools.sim_report import sim_summary
from irf_gait_ros.tools.sim_run import SimResult, run_sim

DEFAULT_MODELS = ("irf", "lip", "irf_full", "world")
DEFAULT_RADII = (0.5, 0.67, 1.0, 2.0, math.inf)
DEFAULT_SPEEDS_KMH = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5)  # at the default 0.33 m step: T = D / v
LOADED_FZ_N = 50.0  # a foot carries load (slip, friction) above this normal force
SETTLE_S = 0.02  # the first moments of a contact are the touch-down, not slip
FRICTION_LOAD_SHARE = 0.2  # friction_needed counts a foot carrying this share of the weight


def default_step_times(step_length_m: float) -> tuple[float, ...]:
    """Step times (s) of the default speeds at ``step_length_m``, on the 4 ms grid."""
    return tuple(round(step_length_m / (v / 3.6) / 0.004) * 0.004 for v in DEFAULT_SPEEDS_KMH)


def cell_figures(result: SimResult) -> dict[str, Any]:
    """The envelope's figures of one closed-loop walk (see the module docstring)."""
    log, config = result.log, result.config
    summary = sim_summary(result)
    torque = np.abs(np.asarray(log.joint_torque)) / JointLimits.of(config).effort
    slip, yaw_slip, friction = 0.0, 0.0, 0.0
    settle = round(SETTLE_S / config.mpc.control_period_s)
    weight = config.robot.mass_kg * config.robot.gravity_mps2
    for wrenches, soles, yaws in (
        (log.wrench_left, log.sole_left, log.sole_yaw_left),
        (log.wrench_right, log.sole_right, log.sole_yaw_right),
    ):
        w, p, yaw = np.asarray(wrenches), np.asarray(soles), np.unwrap(np.asarray(yaws))
        loaded = w[:, 2] > LOADED_FZ_N
        bearing = w[:, 2] > FRICTION_LOAD_SHARE * weight
        if bearing.any():
            ratio = np.hypot(w[bearing, 0], w[bearing, 1]) / w[bearing, 2]
            friction = max(friction, float(np.max(ratio)))
        edges = np.flatnonzero(np.diff(np.concatenate([[0], loaded.astype(int), [0]])))
        for start, end in zip(edges[::2], edges[1::2], strict=True):
            if end - start <= settle:
                continue
            a = start + settle
            slip = max(slip, float(np.max(np.linalg.norm(p[a:end, :2] - p[a, :2], axis=1))))
            yaw_slip = max(yaw_slip, float(np.max(np.abs(yaw[a:end] - yaw[a]))))
    walked = result.footsteps.request
    return {
        "fell": bool(result.fell),
        "steps_completed": int(result.steps_completed),
        "zmp_err_lateral_rms_m": summary["zmp_err_lateral_rms_m"],
        "zmp_err_forward_rms_m": summary["zmp_err_forward_rms_m"],
        "torque_max_frac": float(torque.max()) if torque.size else None,
        "slip_max_m": slip,
        "yaw_slip_max_rad": yaw_slip,
        "friction_needed": friction,
        "step_length_m": walked.step_length_m,
        "speed_kmh": walked.speed_mps * 3.6,
    }


def _cell_job(args: tuple[Config, WalkRequest]) -> dict[str, Any]:
    config, request = args
    base = {
        "model": request.model,
        "radius_m": None if math.isinf(request.radius_m) else request.radius_m,
        "step_time_s": request.step_duration_s,
    }
    try:
        return base | cell_figures(run_sim(config, request))
    except IrfGaitError as exc:  # refused up front (e.g. the support polygon cannot carry it)
        return base | {"fell": None, "steps_completed": 0, "refused": str(exc), "speed_kmh": None}


def run_envelope(
    config: Config,
    models: tuple[str, ...],
    radii: tuple[float, ...],
    step_times: tuple[float, ...],
    step_length_m: float,
    steps: int,
    out: Path,
    jobs: int | None = None,
    runner: CellRunner | None = None,
) -> dict[str, Any]:
    """Every cell, where ``runner`` says (default: ``jobs`` local processes, the cores); writes the
    JSON, heatmaps and table. A request the grid cannot make (ConfigError) is refused before any
    cell runs."""
    # One physics process per cell: the cells themselves fill the cores.
    config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, parallel_physics=False))
    requests = [
        WalkRequest.from_defaults(
            config.gait,
            model=model,
            radius_m=radius,
            step_duration_s=step_time,
            step_length_m=step_length_m,
            steps=steps,
        )
        for model in models
        for radius in radii
        for step_time in step_times
    ]
    out.mkdir(parents=True, exist_ok=True)
    runner = runner or CellRunner(jobs=jobs)
    cells = runner.run(_cell_job, [(config, r) for r in requests], _progress)
    data = {
        "engine": config.sim.engine,
        "terrain": config.terrain.label,
        "step_length_m": step_length_m,
        "steps": steps,
        "models": list(models),
        "radii_m": [None if math.isinf(r) else r for r in radii],
        "step_times_s": list(step_times),
        "cells": cells,
    }
    (out / "envelope.json").write_text(json.dumps(data, indent=1, allow_nan=False))
    write_figures(data, out)
    return data


def write_figures(data: dict[str, Any], out: Path) -> None:
    """The table and a heatmap per model, all on one colour scale, from ``envelope.json``'s data."""
    _write_table(data, out / "envelope.md")
    walked = [
        100 * math.hypot(c["zmp_err_lateral_rms_m"], c["zmp_err_forward_rms_m"])
        for c in data["cells"]
        if c["fell"] is False
    ]
    top = max([1.0, *walked])
    for model in data["models"]:
        _heatmap(data, model, out / f"envelope_{model}.png", top)


def _progress(done: int, total: int, cell: dict[str, Any]) -> None:
    width = 30
    bar = "#" * round(width * done / total)
    radius = "straight" if cell["radius_m"] is None else f"r {cell['radius_m']:g}"
    state = "refused" if cell.get("refused") else "FELL" if cell["fell"] else "walked"
    print(
        f"\r[{bar:<{width}}] {done}/{total} cells, last: {cell['model']} {radius} "
        f"T {cell['step_time_s']:g} s {state}   ",
        end="" if done < total else "\n",
        file=sys.stderr,
        flush=True,
    )


def _label(cell: dict[str, Any]) -> str:
    if cell.get("refused"):
        return "refused"
    if cell["fell"]:
        return f"FELL ({cell['steps_completed']})"
    lat, fwd = cell["zmp_err_lateral_rms_m"], cell["zmp_err_forward_rms_m"]
    return f"{lat * 100:.1f} / {fwd * 100:.1f}"


def _write_table(data: dict[str, Any], path: Path) -> None:
    lines = [
        f"# Turning envelope ({data.get('engine', 'pybullet')}): {data['steps']} steps of "
        f"{data['step_length_m']:g} m "
        "(shortened where the hip yaw needs it)",
        "",
        "Per cell: ZMP error RMS lateral / forward [cm] when walked, FELL (steps done) or refused. "
        "Then the peak joint torque (fraction of its limit), the stance feet's slip [mm, mrad] and the "
        "friction they needed.",
        "",
    ]
    for model in data["models"]:
        cells = [c for c in data["cells"] if c["model"] == model]
        lines += [f"## {model}", "", "| radius \\ step time (speed) | " + " | ".join(
            f"{t:g} s ({_speed(cells, t)})" for t in data["step_times_s"]) + " |",
            "| --- |" + " --- |" * len(data["step_times_s"])]  # fmt: skip
        for radius in data["radii_m"]:
            row = [c for c in cells if c["radius_m"] == radius]
            name = "straight" if radius is None else f"{radius:g} m"
            lines.append(f"| {name} | " + " | ".join(_label(c) for c in row) + " |")
        lines += [
            "",
            "| radius | step time [s] | km/h | torque / limit | slip [mm] | yaw slip [mrad] "
            "| friction needed |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for c in cells:
            if c.get("refused"):
                continue
            name = "straight" if c["radius_m"] is None else f"{c['radius_m']:g}"
            lines.append(
                f"| {name} | {c['step_time_s']:g} | {c['speed_kmh']:.2f} | {c['torque_max_frac']:.2f} | "
                f"{c['slip_max_m'] * 1e3:.1f} | "
                f"{c['yaw_slip_max_rad'] * 1e3:.1f} | {c['friction_needed']:.2f} |"
            )
        lines.append("")
    path.write_text("\n".join(lines))


def _speed(cells: list[dict[str, Any]], step_time: float) -> str:
    speeds = [c["speed_kmh"] for c in cells if c["step_time_s"] == step_time and c.get("speed_kmh")]
    if not speeds:
        return "?"
    lo, hi = min(speeds), max(speeds)
    return f"{hi:.1f} km/h" if abs(hi - lo) < 0.05 else f"{lo:.1f}-{hi:.1f} km/h"


def _heatmap(data: dict[str, Any], model: str, path: Path, top_cm: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    radii, times = data["radii_m"], data["step_times_s"]
    grid = np.full((len(radii), len(times)), np.nan)
    labels = [["" for _ in times] for _ in radii]
    for c in data["cells"]:
        if c["model"] != model:
            continue
        i, j = radii.index(c["radius_m"]), times.index(c["step_time_s"])
        labels[i][j] = _label(c).replace(" / ", "/")
        if not c.get("refused") and not c["fell"]:
            grid[i, j] = 100 * math.hypot(c["zmp_err_lateral_rms_m"], c["zmp_err_forward_rms_m"])
    fig, ax = plt.subplots(figsize=(1.6 * len(times) + 2, 0.8 * len(radii) + 1.5))
    image = ax.imshow(
        grid,
        cmap="viridis",
        vmin=0.0,
        vmax=max(1.0, float(np.nanmax(grid)) if np.isfinite(grid).any() else 1.0),
    )
    for i in range(len(radii)):
        for j in range(len(times)):
            walked = np.isfinite(grid[i, j])
            ax.text(
                j, i, labels[i][j], ha="center", va="center", fontsize=7, color="white" if walked else "red"
            )
    speeds = [f"{data['step_length_m'] / t * 3.6:.1f}" for t in times]
    ax.set_xticks(range(len(times)), [f"{t:g} s\n{v} km/h" for t, v in zip(times, speeds, strict=True)])
    ax.set_yticks(range(len(radii)), ["straight" if r is None else f"r {r:g} m" for r in radii])
    ax.set_title(f"{model}: ZMP error (lateral/forward, cm; colour: their norm), or FELL (steps)")
    fig.colorbar(image, ax=ax, label="ZMP error RMS [cm]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

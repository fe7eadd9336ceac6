"""Pushes: the evaluation's push on the pelvis, and `irf-gait push` (the largest push survived).

The push is a constant force ``impulse / duration`` on the pelvis, in the robot's heading frame,
from the middle of a step's single support (contract). ``irf-gait push`` bisects, per direction
and with the stabilizer on and off, for the largest impulse after which the robot still walks every
step of the walk without a fall: on the walk its gait flags give and, for a turn, on the same walk
straight. The bisections run in parallel processes on the machine's cores, or on a Dask cluster
(``campaign.CellRunner``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.campaign import CellRunner
from irf_gait_ros.tools.disturbances import PUSH_DIRECTIONS, Push
from irf_gait_ros.tools.sim_run import run_sim

FloatArray = NDArray[np.float64]


def survives(config: Config, request: WalkRequest, push: Push, estimator: bool) -> bool:
    """Whether the robot walks every step of ``request`` after ``push`` without falling."""
    result = run_sim(config, request, push=push, estimator=estimator)
    return (
        not result.fell
        and not result.planner_error
        and result.steps_completed == len(result.footsteps.swings)
    )


def bisect_push(
    config: Config, request: WalkRequest, push: Push, max_impulse: float, tolerance: float, estimator: bool
) -> dict[str, Any]:
    """The largest impulse (N s) survived in ``push.direction``, to within ``tolerance``."""
    runs: list[tuple[float, bool]] = []

    def trial(impulse: float) -> bool:
        ok = survives(config, request, dataclasses.replace(push, impulse_ns=impulse), estimator)
        runs.append((impulse, ok))
        return ok

    if not trial(0.0):
        lo, hi = 0.0, 0.0
    elif trial(max_impulse):
        lo, hi = max_impulse, math.inf
    else:
        lo, hi = 0.0, max_impulse
        while hi - lo > tolerance:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if trial(mid) else (lo, mid)
    return {"max_survived_ns": lo, "first_fall_ns": hi if math.isfinite(hi) else None, "runs": runs}


def _job(args: tuple) -> tuple[tuple, dict[str, Any]]:
    key, config, request, push, max_impulse, tolerance, estimator = args
    return key, bisect_push(config, request, push, max_impulse, tolerance, estimator)


def run_push_search(
    config: Config,
    request: WalkRequest,
    out: Path,
    step: int,
    duration_s: float,
    max_impulse: float,
    tolerance: float,
    estimator: bool = True,
    directions: tuple[str, ...] = PUSH_DIRECTIONS,
    runner: CellRunner | None = None,
    phase: str = "middle",
) -> Path:
    """Every (walk, stabilizer, direction) bisection, where ``runner`` says (default: local
    processes on the cores); writes push.json, push.md and push.png."""
    out.mkdir(parents=True, exist_ok=True)
    # One physics process per walk here: the bisections themselves fill the cores.
    config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, parallel_physics=False))
    walks = {"walk": request}
    if not math.isinf(request.radius_m):
        walks["straight"] = request.replace(radius_m=math.inf)
    jobs = []
    for name, walk in walks.items():
        for stabilizer in (True, False):
            cfg = dataclasses.replace(
                config, control=dataclasses.replace(config.control, stabilizer=stabilizer)
            )
            for direction in directions:
                key = (name, stabilizer, direction)
                jobs.append(
                    (
                        key,
                        cfg,
                        walk,
                        Push(0.0, direction, step, duration_s, phase),
                        max_impulse,
                        tolerance,
                        estimator,
                    )
                )

    def progress(done: int, total: int, result: tuple[tuple, dict[str, Any]]) -> None:
        (walk, stabilizer, direction), value = result
        print(f"[{done}/{total}] {walk}, stabilizer {'on' if stabilizer else 'off'}, {direction}: "
              f"{value['max_survived_ns']:.1f} N s", flush=True)  # fmt: skip

    results = dict((runner or CellRunner()).run(_job, jobs, progress))
    rows = []
    for name, walk in walks.items():
        for stabilizer in (True, False):
            for direction in directions:
                r = results[(name, stabilizer, direction)]
                rows.append({
                    "walk": name, "radius_m": walk.radius_m if math.isfinite(walk.radius_m) else "inf",
                    "speed_kmh": walk.speed_mps * 3.6, "direction_turn": walk.direction, "model": walk.model,
                    "stabilizer": stabilizer, "push_direction": direction, "push_step": step,
                    "push_phase": phase,
                    "push_duration_s": duration_s, "estimator": estimator,
                    "step_adjustment": config.control.step_adjustment, **r,
                })  # fmt: skip
    path = out / "push.json"
    path.write_text(
        json.dumps(
            {
                "tolerance_ns": tolerance,
                "max_impulse_ns": max_impulse,
                "terrain": config.terrain.label,
                "rows": rows,
            },
            indent=1,
        )
    )
    _write_table(rows, out / "push.md", max_impulse, directions)
    _plot(rows, out / "push.png", directions)
    return path


_PHASE_WORDS = {"middle": "from the middle of", "start": "from the start of", "end": "ending at the end of"}


def _cell(rows: list[dict[str, Any]], walk: str, stabilizer: bool, direction: str) -> float:
    return next(
        r["max_survived_ns"]
        for r in rows
        if r["walk"] == walk and r["stabilizer"] == stabilizer and r["push_direction"] == direction
    )


def _write_table(
    rows: list[dict[str, Any]], path: Path, max_impulse: float, directions: tuple[str, ...]
) -> None:
    lines = [
        "| walk | stabilizer | " + " | ".join(directions) + " |",
        "| --- | --- | " + " | ".join("---" for _ in directions) + " |",
    ]
    for walk in dict.fromkeys(r["walk"] for r in rows):
        for stabilizer in (True, False):
            cells = []
            for direction in directions:
                v = _cell(rows, walk, stabilizer, direction)
                cells.append(f">= {v:.0f}" if v >= max_impulse else f"{v:.1f}")
            label = f"{walk} (r {next(x['radius_m'] for x in rows if x['walk'] == walk)} m)"
            lines.append(f"| {label} | {'on' if stabilizer else 'off'} | " + " | ".join(cells) + " |")
    first = rows[0]
    lines.append("")
    lines.append(
        f"Largest impulse survived (N s), a push of {first['push_duration_s']} s on the pelvis "
        f"{_PHASE_WORDS[first['push_phase']]} step {first['push_step']}'s single support, "
        f"{first['speed_kmh']:.1f} km/h, model {first['model']}."
    )
    path.write_text("\n".join(lines) + "\n")


def _plot(rows: list[dict[str, Any]], path: Path, directions: tuple[str, ...]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walks = list(dict.fromkeys(r["walk"] for r in rows))
    fig, axes = plt.subplots(1, len(walks), figsize=(6 * len(walks), 4), squeeze=False)
    x = np.arange(len(directions))
    for ax, walk in zip(axes[0], walks, strict=True):
        for k, stabilizer in enumerate((True, False)):
            values = [_cell(rows, walk, stabilizer, d) for d in directions]
            ax.bar(x + (k - 0.5) * 0.38, values, 0.38, label=f"stabilizer {'on' if stabilizer else 'off'}")
        ax.set_xticks(x, directions)
        ax.set_ylabel("largest impulse survived [N s]")
        ax.set_title(walk)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)

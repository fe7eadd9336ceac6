"""`irf-gait bench`: the three planners on the same walk, in one process and one run."""

from __future__ import annotations

import gc
import os
import time
from typing import Any

import numpy as np

from irf_gait_ros.config import Config
from irf_gait_ros.planning.footsteps import plan_footsteps
from irf_gait_ros.planning.models import MODELS
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest


def _stats_ms(seconds: np.ndarray) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}


def run_bench(request: WalkRequest, config: Config) -> dict[str, Any]:
    """Time every control cycle of the same walk for each model (MPC solve and the whole cycle)."""
    footsteps = plan_footsteps(request, config)
    data: dict[str, Any] = {}
    cycles = 0
    for model in MODELS:
        planner = TurningWalkPlanner(config, request.replace(model=model), footsteps)
        gc.collect()
        gc.disable()  # a collection inside a timed cycle measures Python, not the planner
        try:
            log = planner.run()
        finally:
            gc.enable()
        rows = log.rows[1:]
        cycles = len(rows)
        data[model] = {
            "mpc_solve_ms": _stats_ms([r.solve_s for r in rows]),
            "cycle_ms": _stats_ms([r.cycle_s for r in rows]),
            "fallbacks": planner.fallbacks,
        }
    data["cycles"] = cycles
    data["horizon_s"] = planner.horizon.length_s
    data["horizon_samples"] = config.mpc.horizon_samples
    data["world_over_irf_cycle_p50"] = data["world"]["cycle_ms"]["p50"] / data["irf"]["cycle_ms"]["p50"]
    return data


def _rss_mb() -> float:
    """Resident set size of this process (MB), from /proc (Linux)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def run_soak(request: WalkRequest, config: Config, sample_every_steps: int = 50) -> dict[str, Any]:
    """A long walk through the planner's session (as the node runs it): memory per step.

    The walk is planned once; every control cycle then runs the MPC as the node does (no per-cycle
    log is kept). The resident set size is sampled every ``sample_every_steps`` steps.
    """
    from irf_gait_ros.planning.session import DONE, WalkSession

    session = WalkSession(config)
    session.request(request)
    steps = request.steps
    samples: list[tuple[int, float]] = []
    next_sample = 0
    start = time.perf_counter()
    cycles = 0
    while session.state != DONE:
        session.cycle()
        cycles += 1
        if session.steps_done >= next_sample:
            gc.collect()
            samples.append((session.steps_done, _rss_mb()))
            next_sample += sample_every_steps
    rss = np.array([m for _, m in samples])
    settled = rss[len(rss) // 10 :]  # after the first tenth (allocator warm-up)
    return {
        "steps": steps,
        "cycles": cycles,
        "wall_s": time.perf_counter() - start,
        "rss_mb_first": float(rss[0]),
        "rss_mb_after_warmup": float(settled[0]),
        "rss_mb_last": float(rss[-1]),
        "rss_mb_max": float(rss.max()),
        "growth_after_warmup_mb": float(settled[-1] - settled[0]),
        "samples": [{"steps_done": s, "rss_mb": m} for s, m in samples],
    }

"""`irf-gait bench`: the three planners on the same walk, in one process and one run."""

from __future__ import annotations

import gc
from typing import Any

import numpy as np

from irf_gait_ros.config import Config
from irf_gait_ros.footsteps import plan_footsteps
from irf_gait_ros.planner import MODELS, TurningWalkPlanner


def _stats_ms(seconds: np.ndarray) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}


def run_bench(config: Config) -> dict[str, Any]:
    """Time every control cycle of the same walk for each model (MPC solve and the whole cycle)."""
    footsteps = plan_footsteps(config)
    data: dict[str, Any] = {}
    cycles = 0
    for model in MODELS:
        planner = TurningWalkPlanner(config, model, footsteps)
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
    data["horizon_s"] = TurningWalkPlanner(config, "irf", footsteps).horizon.length_s
    data["horizon_samples"] = config.mpc.horizon_samples
    data["world_over_irf_cycle_p50"] = data["world"]["cycle_ms"]["p50"] / data["irf"]["cycle_ms"]["p50"]
    return data

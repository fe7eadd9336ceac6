"""Plan summaries and the JSON of ``irf-gait plan`` (contract: ``plan.json``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.planning.footsteps import FootstepPlan
from irf_gait_ros.planning.planner import PlanLog, TurningWalkPlanner, support_names
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.metrics import world_lip_residual

FloatArray = NDArray[np.float64]


@dataclass
class PlannedWalk:
    """A model's plan and the ``lip`` plan on the same footsteps (the COM-shift reference)."""

    config: Config
    request: WalkRequest
    footsteps: FootstepPlan
    log: PlanLog
    lip_log: PlanLog
    legs_world: FloatArray  # the legs' ZMP shift the plan was made with (world, m; momentum.py)

    @cached_property
    def feet(self) -> dict[str, FloatArray]:
        """World sole positions and yaws of both feet, and the hip-yaw angles (foot yaw - COM heading)."""
        t = self.log.array("t")
        alpha = self.log.array("alpha")
        out: dict[str, FloatArray] = {}
        for side in ("left", "right"):
            states = [self.footsteps.foot_state(side, float(ti)) for ti in t]
            out[f"{side}_foot"] = np.array([s[0] for s in states])
            out[f"{side}_yaw"] = np.array([s[1] for s in states])
            out[f"hip_yaw_{side}"] = out[f"{side}_yaw"] - alpha
        return out

    @property
    def model(self) -> str:
        return self.request.model


def plan_walk(request: WalkRequest, config: Config) -> PlannedWalk:
    """Plan ``request`` with its model and with ``lip`` on the same footsteps."""
    planner = TurningWalkPlanner(config, request)
    log = planner.run()
    lip = request.replace(model="lip")
    lip_log = log if request.model == "lip" else TurningWalkPlanner(config, lip, planner.footsteps).run()
    return PlannedWalk(config, request, planner.footsteps, log, lip_log, planner.impl.momentum.world)


def steady_mask(walk: PlannedWalk) -> NDArray[np.bool_]:
    """Samples of steady walking: after the first step has landed, before the last step lifts off."""
    t = walk.log.array("t")
    swings = walk.footsteps.swings
    if len(swings) < 3:
        return np.ones_like(t, dtype=bool)
    return (t >= swings[0].t_end) & (t <= swings[-1].t_start)


def com_shift(walk: PlannedWalk) -> FloatArray:
    """Lateral IRF distance of this plan's COM from the lip plan's, positive towards the turn centre (m)."""
    kappa = walk.request.curvature
    toward_centre = -1.0 if kappa > 0 else 1.0  # x points right; a left turn's centre is at -x
    return toward_centre * (walk.log.array("com_irf")[:, 0] - walk.lip_log.array("com_irf")[:, 0])


def gait_summary(gait: WalkRequest) -> dict[str, Any]:
    """The walk's gait, as every JSON summary (plan, sim) reports it."""
    return {
        "radius_m": None if math.isinf(gait.radius_m) else gait.radius_m,
        "direction": gait.direction,
        "speed_kmh": gait.speed_mps * 3.6,
        "step_length_m": gait.step_length_m,
        "step_time_s": gait.step_duration_s,
        "steps": gait.steps,
    }


def summary(walk: PlannedWalk) -> dict[str, Any]:
    """The contract's ``summary`` block of ``plan.json``."""
    mask = steady_mask(walk)
    shift = com_shift(walk)[mask]
    dzmp = walk.log.array("dzmp")[mask]
    gait = walk.request
    return {
        "model": walk.model,
        **gait_summary(walk.footsteps.request),  # as walked (steps shortened for a tight turn)
        "step_length_used_m": walk.footsteps.request.step_length_m,
        "com_height_m": walk.config.robot.com_height_m,
        "com_shift_mean_m": float(np.mean(shift)),
        "com_shift_max_m": float(np.max(shift)),
        "dzmp_mean_m": float(np.mean(dzmp)),
        "dzmp_max_m": float(np.max(dzmp)),
        "dzmp_formula_mean_m": gait.speed_mps**2
        * walk.config.robot.com_height_m
        / walk.config.robot.gravity_mps2
        * abs(gait.curvature),
        "duration_s": walk.footsteps.duration_s,
        "mpc_fallbacks": sum(1 for r in walk.log.rows if r.fallback),
        "world_lip_residual_rms_m": plan_residual(walk),
        "mpc_solve_ms_p99": float(np.percentile(walk.log.array("solve_s"), 99) * 1e3),
    }


def plan_residual(walk: PlannedWalk) -> float:
    """The plan's world-frame LIP residual over the steady steps (``metrics.world_lip_residual``)."""
    log = walk.log
    com, zmp, t = log.array("com"), log.array("zmp"), log.array("t")
    return world_lip_residual(com, zmp, t, walk.legs_world, walk.config, steady_mask(walk))


def plan_json(walk: PlannedWalk) -> dict[str, Any]:
    """Everything ``plan.json`` holds: summary, per-sample arrays, footsteps."""
    log, robot = walk.log, walk.config.robot
    feet = walk.feet

    def arr(name: str) -> list:
        return np.round(log.array(name), 6).tolist()

    return {
        "summary": summary(walk),
        "dt": walk.footsteps.dt,
        "t": arr("t"),
        "com": arr("com"),
        "com_vel": arr("com_vel"),
        "zmp": arr("zmp"),
        "com_irf": arr("com_irf"),
        "zmp_irf": arr("zmp_irf"),
        "dzmp": arr("dzmp"),
        "alpha": arr("alpha"),
        "support": support_names(log),
        "com_lip_irf": np.round(walk.lip_log.array("com_irf"), 6).tolist(),
        # The legs' ZMP shift the plan was made with (world, m; zero with --leg-momentum off): the
        # COM moves as the LIP does about zmp + leg_zmp_shift (planning/momentum.py).
        "leg_zmp_shift": np.round(
            walk.legs_world[np.round(log.array("t") / walk.footsteps.dt).astype(int)], 6
        ).tolist(),
        **{k: np.round(v, 6).tolist() for k, v in feet.items()},
        "footsteps": [
            {"side": f.side, "x": f.x, "y": f.y, "yaw": f.yaw, "t_start": f.t_start, "t_end": f.t_end}
            for f in walk.footsteps.footholds
        ],
        "foot_size": [robot.foot_length_m, robot.foot_width_m],
    }

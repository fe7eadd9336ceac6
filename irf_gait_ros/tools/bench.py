"""`irf-gait bench`: the planners on the same walk, in one process and one run, and what the robot
pays each cycle: the whole controller cycle (``GaitController.cycle``, everything the planner node
computes per state) with its split (plan, IK, feedforward, feedback), the estimator per reading and
the simulator's physics step, timed on the closed-loop walk of the simulated robot."""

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


def _percentiles_ms(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99))}


def controller_bench(request: WalkRequest, config: Config) -> dict[str, Any]:
    """The closed-loop walk of ``request`` on the simulated robot, in one process and in turn (the
    estimator, ``GaitController.cycle`` and one physics step each control period), every part timed.

    The robot stands (``sim.settle_s``), walks and comes to rest; the timings are over the walk's
    cycles. A walk that falls is timed up to the fall and says so (``fell``)."""
    from irf_gait_ros.control.gait_controller import GaitController
    from irf_gait_ros.estimation.kinematic_inertial import KinematicInertialEstimator
    from irf_gait_ros.tools.metrics import fall_reason
    from irf_gait_ros.tools.sim_run import measurement_of_estimate
    from sim_bridge.engines import make_simulator

    sim = make_simulator(config)
    try:
        controller, estimator = GaitController(config), KinematicInertialEstimator(config)
        sample = sim.place_and_settle(controller.standing_command().joints)
        controller.request(
            request, measurement_of_estimate(estimator.update(sample.sensors), sample.sensors.foot_wrenches)
        )
        parts: dict[str, list[float]] = {k: [] for k in ("cycle", "plan", "ik", "feedforward", "feedback")}
        estimator_s, physics_s = [], []
        fell = ""
        gc.collect()
        gc.disable()  # a collection inside a timed cycle measures Python, not the controller
        try:
            while controller.session.walking and not fell:
                start = time.perf_counter()
                estimate = estimator.update(sample.sensors)
                estimated = time.perf_counter()
                cycle = controller.cycle(measurement_of_estimate(estimate, sample.sensors.foot_wrenches))
                done = time.perf_counter()
                sim.start(cycle.command.joints)
                sample = sim.wait()
                physics_s.append(time.perf_counter() - done)
                estimator_s.append(estimated - start)
                split = cycle.split
                for name, value in (
                    ("cycle", done - estimated),
                    ("plan", split.plan_s),
                    ("ik", split.ik_s),
                    ("feedforward", split.feedforward_s),
                    ("feedback", split.feedback_s),
                ):
                    parts[name].append(value)
                fell = fall_reason(float(sample.base_pos[2]), sample.pelvis.tilt_rad, config)
        finally:
            gc.enable()
    finally:
        sim.close()
    return {
        "controller_cycle_ms": _stats_ms(parts["cycle"]),
        "controller_split_ms": {
            k: _percentiles_ms(parts[k]) for k in ("plan", "ik", "feedforward", "feedback")
        },
        "estimator_ms": _percentiles_ms(estimator_s),
        "physics_step_ms": _percentiles_ms(physics_s),
        "closed_loop_cycles": len(parts["cycle"]),
        "fell": fell,
    }


def run_bench(request: WalkRequest, config: Config, closed_loop: bool = True) -> dict[str, Any]:
    """Time every control cycle of the same walk for each model (MPC solve and the whole cycle);
    with ``closed_loop``, also the controller on the simulated robot (``controller_bench``)."""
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
        if closed_loop:
            robot = controller_bench(request.replace(model=model), config)
            data["estimator_ms"] = robot.pop("estimator_ms")  # the same estimator for every model:
            data["physics_step_ms"] = robot.pop("physics_step_ms")  # the last walk's figures
            data[model].update(robot)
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

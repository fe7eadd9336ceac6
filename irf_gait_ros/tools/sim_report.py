"""`irf-gait sim` output: sim.json (contract) and the plots of Figs 18/19, top view and wrenches."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from irf_gait_ros.tools.metrics import to_irf_batch
from irf_gait_ros.tools.plots import draw_footprints
from irf_gait_ros.tools.report import PlannedWalk, gait_summary
from irf_gait_ros.tools.sim_run import SimResult, closed_loop_errors, walk_zmp_errors
from irf_gait_ros.tools.twist_walk import twist_tracking

FloatArray = NDArray[np.float64]


def _rows(values: list) -> list:
    return np.round(np.array(values, dtype=float), 6).tolist()


def path_following(result: SimResult) -> dict[str, Any]:
    """How a path walk followed its path: the ground-truth COM's distance to the path (the chain of
    arcs the footsteps were laid on, as far as the walk goes), mean and max over the walk; and the
    COM's lowest speed between the first lift-off and the last touch-down (a stop would show)."""
    fs, log = result.footsteps, result.log
    reach = max(f.y_irf for f in fs.footholds)
    y = np.linspace(0.0, reach, max(2, round(reach / 0.005) + 1))
    path = fs.path.to_world(np.zeros_like(y), y)
    distance, _ = cKDTree(path).query(np.asarray(log.com)[:, :2])  # to within 2.5 mm
    t = np.asarray(log.t)
    walking = (t >= fs.swings[0].t_end) & (t <= fs.swings[-1].t_start)
    speed = np.linalg.norm(np.asarray(log.com_vel)[:, :2], axis=1)
    return {
        "path_length_m": float(reach),
        "path_com_distance_mean_m": float(np.mean(distance)),
        "path_com_distance_max_m": float(np.max(distance)),
        "com_speed_min_walking_mps": float(np.min(speed[walking])) if walking.any() else None,
    }


def terrain_summary(result: SimResult) -> dict[str, Any]:
    """The floor walked (``--terrain``; "flat" without one) and the first step that meets it: the
    first swing whose planned foothold is more than 1 mm higher or lower, anywhere on its sole (a
    2 cm grid), than the floor the robot started on (null: none)."""
    terrain, robot = result.config.terrain, result.config.robot
    if terrain.flat:
        return {"terrain": terrain.label, "terrain_met_at_step": None}
    half_length, half_width = 0.5 * robot.foot_length_m, 0.5 * robot.foot_width_m
    grid_u = np.linspace(-half_length, half_length, round(2 * half_length / 0.02) + 1)
    grid_v = np.linspace(-half_width, half_width, round(2 * half_width / 0.02) + 1)
    points = [(float(u), float(v)) for u in grid_u for v in grid_v]

    def heights(foothold) -> list[float]:
        c, s = np.cos(foothold.yaw), np.sin(foothold.yaw)
        return [terrain.height_at(foothold.x + c * u - s * v, foothold.y + s * u + c * v) for u, v in points]

    footholds = result.footsteps.footholds  # the two standing feet first, then one per swing
    start = float(np.mean([h for f in footholds[:2] for h in heights(f)]))
    met = next(
        (k - 1 for k, f in enumerate(footholds[2:], 2) if max(abs(h - start) for h in heights(f)) > 1e-3),
        None,
    )
    return {"terrain": terrain.label, "terrain_met_at_step": met}


def sim_summary(result: SimResult) -> dict[str, Any]:
    return {
        "model": result.model,
        **gait_summary(result.footsteps.request),  # as walked (steps shortened for a tight turn)
        "fell": result.fell,
        "fall_reason": result.fall_reason,
        "planner_error": result.planner_error,
        "steps_completed": result.steps_completed,
        **walk_zmp_errors(result),
        # JSON has no NaN: a figure that was not measured (no estimator, no sample) is null.
        **{k: (None if math.isnan(v) else v) for k, v in closed_loop_errors(result).items()},
        "engine": result.config.sim.engine,
        **terrain_summary(result),
        "stabilizer": result.config.control.stabilizer,
        "step_adjustment": result.config.control.step_adjustment,
        "estimator": result.estimator,
        "sensor_noise": result.config.sim.sensor_noise,
        "step_length_used_m": result.footsteps.request.step_length_m,  # after any shortening
        **({"push": result.push} if result.push is not None else {}),
        **({"command_hold": result.command_hold.as_dict()} if result.command_hold is not None else {}),
        **(path_following(result) if result.footsteps.request.path is not None else {}),
        **(velocity_tracking(result) if result.commands is not None else {}),
        "realtime_factor": result.realtime_factor,
        "sim_time_s": result.sim_s,
        "ik_position_error_max_m": float(np.max(result.log.ik_position_error_m)) if result.log.t else 0.0,
        "ik_orientation_error_max_rad": float(np.max(result.log.ik_orientation_error_rad))
        if result.log.t
        else 0.0,
    }


def velocity_tracking(result: SimResult) -> dict[str, Any]:
    """The velocity commands walked (``twist_walk.twist_tracking``) and their saturations and refusals."""
    log = result.log
    tracking = twist_tracking(
        np.array(log.t), np.array(log.base_pos), np.array(log.base_yaw), log.support, result.commands
    )
    return {
        "twist_tracking": tracking,
        "twist_notes": list(result.commands.notes),
        "walks": len(result.plans),
    }


def sim_json(result: SimResult) -> dict[str, Any]:
    log = result.log
    data: dict[str, Any] = {"summary": sim_summary(result), "dt": result.config.mpc.control_period_s}
    for name in (
        "t", "zmp_ref", "zmp_meas", "cop_contact", "com", "base_pos", "wrench_left", "wrench_right",
        "sole_left", "sole_right", "zmp_ref_irf", "zmp_meas_irf", "com_ref", "zmp_cmd", "com_est",
        "com_vel_est", "com_vel", "dcm_error",
    ):  # fmt: skip
        data[name] = _rows(getattr(log, name))
    data["support"] = list(log.support)
    data["base_yaw"] = list(log.base_yaw)
    if result.commands is not None:
        data["twist_cmd"] = list(log.twist_cmd)
    extra = ()
    if result.config.control.step_adjustment:  # the swing foot's foothold, moved or not
        extra = ("step_offset_irf", "step_foothold")
        for name in extra:
            data[name] = _rows(getattr(log, name))
    # JSON has no NaN: samples without a measurement (no foot loaded, no estimator) are null.
    names = (
        "zmp_meas",
        "cop_contact",
        "zmp_meas_irf",
        "zmp_cmd",
        "com_est",
        "com_vel_est",
        "dcm_error",
        *extra,
    )
    for name in names:
        data[name] = [None if any(map(math.isnan, v)) else v for v in data[name]]
    return data


def zmp_tracking_figure(results: list[SimResult], path: Path) -> None:
    """Figs 18/19: planned vs measured ZMP in the IRF, lateral and forward, one column per model."""
    fig, axes = plt.subplots(2, len(results), figsize=(7 * len(results), 6), squeeze=False)
    for col, result in enumerate(results):
        t = np.array(result.log.t)
        ref, meas = np.array(result.log.zmp_ref_irf), np.array(result.log.zmp_meas_irf)
        cmd = to_irf_batch(result.footsteps.path, np.array(result.log.zmp_cmd), ref[:, 1])
        err = walk_zmp_errors(result)
        for row, (axis, name) in enumerate(((0, "lateral x"), (1, "forward y"))):
            ax = axes[row, col]
            ax.plot(t, ref[:, axis] * 100 if axis == 0 else ref[:, axis], "k-", lw=1, label="planned")
            scale = 100 if axis == 0 else 1
            if result.config.control.stabilizer:
                ax.plot(t, cmd[:, axis] * scale, "b-", lw=0.7, label="commanded (stabilizer)")
            ax.plot(t, meas[:, axis] * scale, "r-", lw=0.7, label="measured (F/T)")
            ax.set_ylabel(f"IRF {name} [{'cm' if axis == 0 else 'm'}]")
            ax.legend(fontsize=8)
        axes[0, col].set_title(
            f"{result.model}: lateral RMS error {err['zmp_err_lateral_rms_m'] * 100:.1f} cm"
            + (" (fell)" if result.fell else ""),
            fontsize=10,
        )
        axes[1, col].set_xlabel("t [s]")
    fig.suptitle("Figs 18/19: ZMP reference vs measured, in the IRF")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def top_view_figure(result: SimResult, planned: PlannedWalk, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_footprints(ax, planned)
    com, meas, ref = np.array(result.log.com), np.array(result.log.zmp_meas), np.array(result.log.zmp_ref)
    ax.plot(ref[:, 0], ref[:, 1], "k-", lw=0.8, label="planned ZMP")
    ax.plot(meas[:, 0], meas[:, 1], "r.", ms=1, label="measured ZMP")
    ax.plot(com[:, 0], com[:, 1], "g-", lw=1.2, label="COM (sim)")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.set_title(
        f"top view, {result.model}" + (f" - fell: {result.fall_reason}" if result.fell else ""), fontsize=9
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def wrench_figure(result: SimResult, path: Path) -> None:
    t = np.array(result.log.t)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for ax, side in zip(axes, ("left", "right"), strict=True):
        w = np.array(getattr(result.log, f"wrench_{side}"))
        for k, name in enumerate(("fx", "fy", "fz")):
            ax.plot(t, w[:, k], lw=0.8, label=name)
        ax.set_ylabel(f"{side} foot [N]")
        ax.legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("ground wrench on each foot (ankle F/T sensors)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def closed_loop_figure(result: SimResult, path: Path) -> None:
    """DCM tracking (the estimate placed on the plan minus the plan) and the estimator against the
    simulator's ground truth: COM position and velocity errors, world axes."""
    t = np.array(result.log.t)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    panels = (
        (np.array(result.log.dcm_error) * 100, "DCM error [cm]"),
        (
            (np.array(result.log.com_est) - np.array(result.log.com))[:, :2] * 1000,
            "COM estimate - truth [mm]",
        ),
        (
            (np.array(result.log.com_vel_est) - np.array(result.log.com_vel))[:, :2] * 100,
            "COM velocity estimate - truth [cm/s]",
        ),
    )
    for ax, (values, label) in zip(axes, panels, strict=True):
        for k, name in enumerate(("x", "y")):
            ax.plot(t, values[:, k], lw=0.8, label=name)
        ax.set_ylabel(label)
        ax.legend(fontsize=8, ncol=2)
    axes[-1].set_xlabel("t [s]")
    errors = closed_loop_errors(result)
    fig.suptitle(
        f"{result.model}: DCM error RMS {errors['dcm_err_rms_m'] * 100:.2f} cm; estimator COM "
        f"{errors['estimator_com_err_rms_m'] * 1000:.1f} mm, velocity "
        f"{errors['estimator_com_vel_err_rms_mps'] * 100:.2f} cm/s RMS",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def phase_errors(result: SimResult, bins: int = 10) -> dict[str, FloatArray]:
    """RMS over the inner swings (the first and last left out) of measured minus planned and
    measured minus commanded ZMP, in the IRF (lateral, forward), per tenth of single support (m):
    where in a step the tracking error is made."""
    t = np.array(result.log.t)
    ref = np.array(result.log.zmp_ref_irf)
    meas = np.array(result.log.zmp_meas_irf)
    cmd = to_irf_batch(result.footsteps.path, np.array(result.log.zmp_cmd), ref[:, 1])
    sums = {"planned": np.zeros((bins, 2)), "commanded": np.zeros((bins, 2))}
    counts = np.zeros(bins)
    for swing in result.footsteps.swings[1:-1]:
        inside = (t > swing.t_start) & (t < swing.t_end) & np.all(np.isfinite(meas), axis=1)
        phase = (
            ((t[inside] - swing.t_start) / (swing.t_end - swing.t_start) * bins).astype(int).clip(0, bins - 1)
        )
        np.add.at(counts, phase, 1.0)
        np.add.at(sums["planned"], phase, (meas[inside] - ref[inside]) ** 2)
        np.add.at(sums["commanded"], phase, (meas[inside] - cmd[inside]) ** 2)
    with np.errstate(invalid="ignore"):
        return {k: np.sqrt(v / counts[:, None]) for k, v in sums.items()}


def phase_figure(result: SimResult, path: Path) -> None:
    """The ZMP errors of ``phase_errors`` as bars: lift-off on the left, touch-down on the right."""
    errors = phase_errors(result)
    x = (np.arange(10) + 0.5) / 10
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (axis, name) in zip(axes, ((0, "lateral"), (1, "forward")), strict=True):
        ax.bar(x - 0.02, errors["planned"][:, axis] * 100, 0.04, label="measured - planned")
        ax.bar(x + 0.02, errors["commanded"][:, axis] * 100, 0.04, label="measured - commanded")
        ax.set_xlabel("phase of single support (0: lift-off, 1: touch-down)")
        ax.set_title(f"{name} ZMP error RMS")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("[cm]")
    fig.suptitle(f"{result.model}: where in a step the ZMP error is made (inner swings)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)

"""How a walk is judged, one definition each for the CLI and the ROS demo: falls, and the ZMP
tracking error in the IRF with the measured ZMP placed on the planned footholds."""

from __future__ import annotations

import contextlib
import math

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.irf_frame import ReferencePath

FloatArray = NDArray[np.float64]


def fall_reason(pelvis_height_m: float, pelvis_tilt_rad: float, config: Config) -> str:
    """Why the robot counts as fallen (pelvis below ``sim.fall_height_m`` or tilted past
    ``sim.fall_tilt_rad``: a tumbling robot bounces back up), or "" while it stands."""
    if pelvis_height_m < config.sim.fall_height_m:
        return f"the pelvis dropped to {pelvis_height_m:.2f} m"
    if pelvis_tilt_rad > config.sim.fall_tilt_rad:
        return f"the pelvis tilted {pelvis_tilt_rad:.2f} rad"
    return ""


def to_irf_batch(path: ReferencePath, points: FloatArray, y_hints: FloatArray) -> FloatArray:
    """World points (n, 2) in the IRF, NaN where a point is missing or past the turn centre."""
    points = np.asarray(points, float).reshape(-1, 2)
    hints = np.asarray(y_hints, float).reshape(-1)
    irf = np.full_like(points, np.nan)
    ok = np.all(np.isfinite(points), axis=1)
    if not np.any(ok):
        return irf
    try:
        irf[ok] = path.to_irf(points[ok], hints[ok])
    except IrfGaitError:  # some ZMP past the turn centre (a falling robot): point by point
        for i in np.flatnonzero(ok):
            with contextlib.suppress(IrfGaitError):
                irf[i] = path.to_irf(points[i], hints[i])
    return irf


def zmp_errors(zmp_ref_irf: FloatArray, zmp_meas_irf: FloatArray, mask: NDArray[np.bool_] | None = None):
    """RMS of measured minus planned ZMP in the IRF (lateral x, forward y) over the valid samples
    (and ``mask``), m."""
    ref, meas = np.asarray(zmp_ref_irf, float).reshape(-1, 2), np.asarray(zmp_meas_irf, float).reshape(-1, 2)
    ok = np.all(np.isfinite(meas), axis=1)
    if mask is not None:
        ok &= mask
    if not np.any(ok):
        return {"zmp_err_lateral_rms_m": math.nan, "zmp_err_forward_rms_m": math.nan}
    err = meas[ok] - ref[ok]
    return {
        "zmp_err_lateral_rms_m": float(np.sqrt(np.mean(err[:, 0] ** 2))),
        "zmp_err_forward_rms_m": float(np.sqrt(np.mean(err[:, 1] ** 2))),
        "zmp_err_lateral_mean_m": float(np.mean(err[:, 0])),
    }


def world_lip_residual(
    com: FloatArray, zmp: FloatArray, t: FloatArray, legs_world: FloatArray, config: Config, mask=None
) -> float:
    """RMS (m) over the samples of ``mask`` (all by default) of ``(zmp + d) - (com - comddot /
    omega^2)`` in the world: zero
    for a plan that obeys the point-mass LIP whose pendulum point is the ZMP shifted by the legs'
    momentum ``d`` (``planning/momentum.py``; zeros for the paper's LIP). ``com``, ``zmp`` (n, 2)
    world, m, at times ``t`` (s) of the walk's timeline, a whole walk's consecutive samples;
    ``legs_world`` (timeline, 2), m.

    The COM's acceleration is its central difference, which at ``t_k`` spans control periods
    ``k - 1`` and ``k``: it sees the mean of their shifts."""
    dt, omega = config.mpc.control_period_s, config.robot.omega
    acc = np.gradient(np.gradient(np.asarray(com, float), dt, axis=0), dt, axis=0)
    k = np.round(np.asarray(t, float) / dt).astype(int)
    legs = np.asarray(legs_world, float)
    shift = 0.5 * (legs[np.clip(k - 1, 0, len(legs) - 1)] + legs[np.clip(k, 0, len(legs) - 1)])
    residual = np.linalg.norm(
        np.asarray(zmp, float) + shift - (np.asarray(com, float) - acc / omega**2), axis=1
    )
    if mask is not None:
        residual = residual[mask]
    return float(np.sqrt(np.mean(residual**2)))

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

"""Measurements placed on the planned footholds: how the robot sees itself against its plan.

The robot knows where its soles are only from its plan (it has no absolute position), and it senses
the ZMP and its COM relative to the soles. A drift of the whole robot over the floor (its feet land
a few mm short of the plan each step) is then neither a ZMP error nor a COM error.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.control.dynamics import SoleTargets
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.robot.interface import CONTACT_FZ_N

FloatArray = NDArray[np.float64]


def _rotation_2d(yaw: float) -> FloatArray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def zmp_on_plan(sole_wrenches: dict[str, FloatArray], soles_planned: SoleTargets) -> FloatArray | None:
    """The ZMP (world xy, m) of the ground wrenches on the soles, each foot's centre of pressure
    carried to its planned sole pose; None when no foot carries load.

    ``sole_wrenches``: side -> ``[f, m]`` in that sole's own axes, moment about the sole centre on
    the ground (N, N m), as the ankle F/T sensor gives it. A foot's centre of pressure in its sole
    frame is ``(-m_y / f_z, m_x / f_z)``; the ZMP is their ``f_z``-weighted mean.
    """
    total, placed = 0.0, np.zeros(2)
    for side in SIDES:
        w = np.asarray(sole_wrenches[side], float)
        if w[2] <= CONTACT_FZ_N:
            continue
        centre, yaw = soles_planned[side]
        local = np.array([-w[4], w[3]]) / w[2]
        placed += w[2] * (np.asarray(centre, float)[:2] + _rotation_2d(yaw) @ local)
        total += w[2]
    return placed / total if total > 0.0 else None


def point_on_plan(
    point: FloatArray,
    velocity: FloatArray,
    soles_measured: dict[str, tuple[FloatArray, FloatArray]],
    sole_forces: dict[str, float],
    soles_planned: SoleTargets,
) -> tuple[FloatArray, FloatArray] | None:
    """A measured point and velocity (world xy) placed on the planned footholds.

    The point's offset from each loaded sole (``soles_measured``: side -> (centre xyz, rotation 3x3))
    is carried from the measured sole pose to the planned one, weighted by the sole's vertical force
    (N); None when no foot carries load.
    """
    total, placed, turned = 0.0, np.zeros(2), np.zeros(2)
    for side in SIDES:
        fz = float(sole_forces[side])
        if fz <= 0.0:
            continue
        planned, yaw = soles_planned[side]
        centre, rot = soles_measured[side]
        rz = _rotation_2d(yaw - float(np.arctan2(rot[1, 0], rot[0, 0])))
        placed += fz * (planned[:2] + rz @ (np.asarray(point)[:2] - centre[:2]))
        turned += fz * (rz @ np.asarray(velocity)[:2])
        total += fz
    return (placed / total, turned / total) if total > 0.0 else None

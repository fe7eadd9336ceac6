"""Measurements placed on the planned footholds: how the robot sees itself against its plan.

The robot knows where its soles are only from its plan (it has no absolute position), and it senses
the ZMP and its COM relative to the soles. A drift of the whole robot over the floor (its feet land
a few mm short of the plan each step) is then neither a ZMP error nor a COM error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.robot.dynamics import SoleTargets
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
    total, px, py, vx, vy = 0.0, 0.0, 0.0, 0.0, 0.0
    point_x, point_y = np.asarray(point, float)[:2].tolist()
    vel_x, vel_y = np.asarray(velocity, float)[:2].tolist()
    for side in SIDES:  # scalar arithmetic: the control cycle's hot path
        fz = float(sole_forces[side])
        if fz <= 0.0:
            continue
        planned, yaw = soles_planned[side]
        centre, rot = soles_measured[side]
        turn = yaw - math.atan2(rot[1, 0], rot[0, 0])
        c, s = math.cos(turn), math.sin(turn)
        (ax, ay), (cx, cy) = planned[:2].tolist(), centre[:2].tolist()
        dx, dy = point_x - cx, point_y - cy
        px += fz * (ax + c * dx - s * dy)
        py += fz * (ay + s * dx + c * dy)
        vx += fz * (c * vel_x - s * vel_y)
        vy += fz * (s * vel_x + c * vel_y)
        total += fz
    if total <= 0.0:
        return None
    return np.array([px / total, py / total]), np.array([vx / total, vy / total])

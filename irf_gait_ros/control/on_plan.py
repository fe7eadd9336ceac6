"""Measurements placed on the planned footholds: how the robot sees itself against its plan.

The robot knows where its soles are only from its plan (it has no absolute position), and it senses
the ZMP and its COM relative to the soles. A drift of the whole robot over the floor (its feet land
a few mm short of the plan each step) is then neither a ZMP error nor a COM error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel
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
    (c_left, r_left), (c_right, r_right) = soles_measured["left"], soles_measured["right"]
    (p_left, yaw_left), (p_right, yaw_right) = soles_planned["left"], soles_planned["right"]
    out = np.empty((2, 2))
    placed = _point_on_plan(
        np.asarray(point, float), np.asarray(velocity, float), np.asarray(c_left, float),
        np.asarray(r_left, float), float(sole_forces["left"]), np.asarray(c_right, float),
        np.asarray(r_right, float), float(sole_forces["right"]), np.asarray(p_left, float), float(yaw_left),
        np.asarray(p_right, float), float(yaw_right), out,
    )  # fmt: skip
    return (out[0], out[1]) if placed else None


@kernel("b1(f8[:], f8[:], f8[:], f8[:, :], f8, f8[:], f8[:, :], f8, f8[:], f8, f8[:], f8, f8[:, ::1])")
def _point_on_plan(
    point: FloatArray, velocity: FloatArray, c_left: FloatArray, r_left: FloatArray, f_left: float,
    c_right: FloatArray, r_right: FloatArray, f_right: float, p_left: FloatArray, yaw_left: float,
    p_right: FloatArray, yaw_right: float, out: FloatArray,
) -> bool:  # fmt: skip
    """``point_on_plan`` on arrays (rows of ``out``: the placed point, its velocity); False when no
    foot carries load."""
    total, px, py, vx, vy = 0.0, 0.0, 0.0, 0.0, 0.0
    for side in range(2):
        fz = f_left if side == 0 else f_right
        if fz <= 0.0:
            continue
        centre, rot = (c_left, r_left) if side == 0 else (c_right, r_right)
        planned, yaw = (p_left, yaw_left) if side == 0 else (p_right, yaw_right)
        turn = yaw - math.atan2(rot[1, 0], rot[0, 0])
        c, s = math.cos(turn), math.sin(turn)
        dx, dy = point[0] - centre[0], point[1] - centre[1]
        px += fz * (planned[0] + c * dx - s * dy)
        py += fz * (planned[1] + s * dx + c * dy)
        vx += fz * (c * velocity[0] - s * velocity[1])
        vy += fz * (s * velocity[0] + c * velocity[1])
        total += fz
    if total <= 0.0:
        return False
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = px / total, py / total, vx / total, vy / total
    return True

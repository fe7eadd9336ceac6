"""From ankle force/torque readings to the ground's wrench on each foot and the ZMP.

A six-axis sensor between the ankle and the sole plate measures the wrench ``(F_s, M_s)`` the ankle
applies to the foot (world axes, moment about the sensor origin ``A``). The foot's own dynamics
(mass ``m``, centre of mass ``C``, acceleration ``a``) close the balance, so the ground's wrench on the
foot about the sole centre ``S`` is (angular inertia of the sole plate neglected)

    F_g = m (a - g) - F_s
    M_g = (C - S) x m (a - g) - M_s - (A - S) x F_s

and the ZMP of both feet, on the ground plane z = 0, is where the total ground moment has no
horizontal part:

    p_x = sum(-M_y + x_S F_z - z_S F_x) / sum F_z,   p_y = sum(M_x + y_S F_z - z_S F_y) / sum F_z

over the feet in contact (``F_z`` above a small threshold, so a swinging foot adds no noise).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from irf_gait_ros.robot.interface import CONTACT_FZ_N

FloatArray = NDArray[np.float64]


def ground_wrench(
    sensor_force: ArrayLike,
    sensor_moment: ArrayLike,
    sensor_origin: ArrayLike,
    sole_centre: ArrayLike,
    foot_mass: float,
    foot_com: ArrayLike,
    foot_acc: ArrayLike,
    gravity: ArrayLike,
) -> FloatArray:
    """The ground's wrench ``[fx, fy, fz, tx, ty, tz]`` on the foot, world axes, about the sole centre."""
    fs, ms = np.asarray(sensor_force, float), np.asarray(sensor_moment, float)
    a_s = np.asarray(sensor_origin, float) - np.asarray(sole_centre, float)
    c_s = np.asarray(foot_com, float) - np.asarray(sole_centre, float)
    inertial = foot_mass * (np.asarray(foot_acc, float) - np.asarray(gravity, float))
    force = inertial - fs
    # Cross products as skew matrices: np.cross costs ~0.1 ms per 3-vector call here.
    moment = pin.skew(c_s) @ inertial - ms - pin.skew(a_s) @ fs
    return np.concatenate([force, moment])


def to_sole_frame(wrench_world: ArrayLike, sole_rotation: ArrayLike) -> FloatArray:
    """A wrench ``[f, m]`` in world axes as seen in the sole's axes (same reference point)."""
    w, rot = np.asarray(wrench_world, float), np.asarray(sole_rotation, float)
    return np.concatenate([rot.T @ w[:3], rot.T @ w[3:]])


def zmp_from_wrenches(
    wrenches: ArrayLike, sole_centres: ArrayLike, fz_min: float = CONTACT_FZ_N
) -> FloatArray | None:
    """ZMP (x, y) on z = 0 from ground wrenches (k, 6) about sole centres (k, 3); None when airborne."""
    w = np.atleast_2d(np.asarray(wrenches, float))
    s = np.atleast_2d(np.asarray(sole_centres, float))
    contact = w[:, 2] > fz_min
    if not np.any(contact):
        return None
    w, s = w[contact], s[contact]
    fz = np.sum(w[:, 2])
    px = np.sum(-w[:, 4] + s[:, 0] * w[:, 2] - s[:, 2] * w[:, 0]) / fz
    py = np.sum(w[:, 3] + s[:, 1] * w[:, 2] - s[:, 2] * w[:, 1]) / fz
    return np.array([px, py])

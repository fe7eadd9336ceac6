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
from numpy.typing import ArrayLike, NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.robot.interface import CONTACT_FZ_N

FloatArray = NDArray[np.float64]


# Compiled (``irf_gait_ros/compiled.py``): the bridge runs these for both feet every control period,
# and in numpy their dozens of 3-vector calls were a sixth of its step (profiled on issue 23).


@kernel("void(f8[::1], f8[::1], f8[::1], f8[::1], f8, f8[::1], f8[::1], f8[::1], f8[::1])")
def _ground_wrench(
    fs: FloatArray, ms: FloatArray, origin: FloatArray, sole: FloatArray, mass: float, com: FloatArray,
    acc: FloatArray, gravity: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """``ground_wrench`` into ``out`` (6,): ``F_g = m (a - g) - F_s``,
    ``M_g = (C - S) x m (a - g) - M_s - (A - S) x F_s`` (the module docstring)."""
    ax, ay, az = origin[0] - sole[0], origin[1] - sole[1], origin[2] - sole[2]
    cx, cy, cz = com[0] - sole[0], com[1] - sole[1], com[2] - sole[2]
    ix, iy, iz = mass * (acc[0] - gravity[0]), mass * (acc[1] - gravity[1]), mass * (acc[2] - gravity[2])
    out[0], out[1], out[2] = ix - fs[0], iy - fs[1], iz - fs[2]
    out[3] = (cy * iz - cz * iy) - ms[0] - (ay * fs[2] - az * fs[1])
    out[4] = (cz * ix - cx * iz) - ms[1] - (az * fs[0] - ax * fs[2])
    out[5] = (cx * iy - cy * ix) - ms[2] - (ax * fs[1] - ay * fs[0])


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
    out = np.empty(6)
    vectors = (sensor_force, sensor_moment, sensor_origin, sole_centre)
    fs, ms, origin, sole = (np.ascontiguousarray(v, float) for v in vectors)
    com, acc, g = (np.ascontiguousarray(v, float) for v in (foot_com, foot_acc, gravity))
    _ground_wrench(fs, ms, origin, sole, float(foot_mass), com, acc, g, out)
    return out


@kernel("void(f8[::1], f8[:, ::1], f8[::1])")
def _to_sole_frame(w: FloatArray, rot: FloatArray, out: FloatArray) -> None:
    """``to_sole_frame`` into ``out`` (6,): ``R^T f`` and ``R^T m``."""
    for i in range(3):
        out[i] = rot[0, i] * w[0] + rot[1, i] * w[1] + rot[2, i] * w[2]
        out[3 + i] = rot[0, i] * w[3] + rot[1, i] * w[4] + rot[2, i] * w[5]


def to_sole_frame(wrench_world: ArrayLike, sole_rotation: ArrayLike) -> FloatArray:
    """A wrench ``[f, m]`` in world axes as seen in the sole's axes (same reference point)."""
    out = np.empty(6)
    _to_sole_frame(np.ascontiguousarray(wrench_world, float), np.ascontiguousarray(sole_rotation, float), out)
    return out


@kernel("b1(f8[:, ::1], f8[:, ::1], f8, f8[::1])")
def _zmp(w: FloatArray, s: FloatArray, fz_min: float, out: FloatArray) -> bool:
    """``zmp_from_wrenches`` into ``out`` (2,); False when no foot is in contact (``out`` untouched)."""
    fz = num_x = num_y = 0.0
    contact = False
    for k in range(w.shape[0]):
        if w[k, 2] > fz_min:
            contact = True
            fz += w[k, 2]
            num_x += -w[k, 4] + s[k, 0] * w[k, 2] - s[k, 2] * w[k, 0]
            num_y += w[k, 3] + s[k, 1] * w[k, 2] - s[k, 2] * w[k, 1]
    if contact:
        out[0], out[1] = num_x / fz, num_y / fz
    return contact


def zmp_from_wrenches(
    wrenches: ArrayLike, sole_centres: ArrayLike, fz_min: float = CONTACT_FZ_N
) -> FloatArray | None:
    """ZMP (x, y) on z = 0 from ground wrenches (k, 6) about sole centres (k, 3); None when airborne."""
    w = np.ascontiguousarray(np.atleast_2d(np.asarray(wrenches, float)))
    s = np.ascontiguousarray(np.atleast_2d(np.asarray(sole_centres, float)))
    out = np.empty(2)
    return out if _zmp(w, s, float(fz_min), out) else None

"""Support polygons and the allowable ZMP region (AZR, Fig. 9) expressed in the IRF.

In the world a foot is a rotated rectangle; in double support the support polygon is the convex hull
of both (Fig. 9: the feet point in different directions while turning). The decoupled MPC of the IRF
needs, per axis, an interval for the ZMP: an axis-aligned *IRF box* whose image in the world lies
inside the support polygon shrunk by a safety margin. The IRF is curvilinear, so a box that fits the
foot in the world is bent when mapped; :func:`fit_irf_box` shrinks the nominal box until every point
of its boundary, mapped to the world, keeps the margin.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull

from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.irf_frame import ReferencePath

FloatArray = NDArray[np.float64]

_EDGE_SAMPLES = 9  # points per box edge checked in the world (the bend between them is < 1e-5 m)


def foot_rectangle(center: ArrayLike, yaw: float, length: float, width: float) -> FloatArray:
    """Corners (4, 2), counter-clockwise, of a sole of ``length`` x ``width`` (m) at ``center``, ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float) * [length / 2, width / 2]
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(center, float) + local @ rot.T


def convex_polygon(points: ArrayLike) -> FloatArray:
    """Convex hull of ``points`` (n, 2) as counter-clockwise vertices (scipy's Qhull)."""
    pts = np.asarray(points, float)
    return pts[ConvexHull(pts).vertices]


def halfplanes(vertices: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(A, b)`` with ``A p <= b`` for a counter-clockwise convex polygon; rows of A are unit normals."""
    v = np.asarray(vertices, float)
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.sum(normals * v, axis=1)


def signed_distance_inside(A: FloatArray, b: FloatArray, p: ArrayLike) -> FloatArray:
    """Distance (m) of points ``p`` (..., 2) inside the polygon's edges: > 0 inside, < 0 outside."""
    p = np.asarray(p, float)
    return np.min(b - p @ A.T, axis=-1)


def _edge(lo: FloatArray, hi: FloatArray, axis: int, at: float) -> FloatArray:
    """Points on the box edge where coordinate ``axis`` equals ``at``, shape (_EDGE_SAMPLES, 2)."""
    other = 1 - axis
    pts = np.empty((_EDGE_SAMPLES, 2))
    pts[:, axis] = at
    pts[:, other] = np.linspace(lo[other], hi[other], _EDGE_SAMPLES)
    return pts


def box_boundary(lo: ArrayLike, hi: ArrayLike) -> FloatArray:
    """Points on the whole boundary of the IRF box ``[lo, hi]`` (x, y), shape (4 * _EDGE_SAMPLES, 2)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.concatenate([_edge(lo, hi, axis, bound[axis]) for axis in (0, 1) for bound in (lo, hi)])


def fit_irf_box(
    path: ReferencePath,
    lo: ArrayLike,
    hi: ArrayLike,
    polygon: tuple[FloatArray, FloatArray],
    margin: float,
) -> tuple[FloatArray, FloatArray]:
    """Move the sides of the IRF box ``[lo, hi]`` inward until its world image keeps ``margin`` (m).

    The IRF bends a box asymmetrically (on the outer side of a turn its forward extent grows with the
    radius ratio; on the inner side its corners bulge toward the centre), so each side moves on its
    own: every pass measures, per side, how far the worst point of that edge (corners included) lies
    outside the margin, and moves that side inward by that distance. Sides only move inward, and
    the loop ends when every edge keeps the margin, so the box's whole boundary, mapped to the world,
    is at least ``margin`` inside the polygon ``(A, b)`` (edges sampled every 1/8 of their length;
    the bend between samples is below 1e-5 m). Raises InvalidRequestError when no box fits.
    """
    fitted_lo, fitted_hi = fit_irf_boxes(
        path, np.reshape(lo, (1, 2)), np.reshape(hi, (1, 2)), polygon, margin
    )
    return fitted_lo[0], fitted_hi[0]


def fit_irf_boxes(
    path: ReferencePath,
    lo: ArrayLike,
    hi: ArrayLike,
    polygon: tuple[FloatArray, FloatArray],
    margin: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`fit_irf_box` for ``M`` boxes ``[lo_i, hi_i]`` (each (M, 2)) in one polygon, every pass
    over all the boxes not yet fitted at once (a walk's double supports fit thousands of them)."""
    A, b = polygon
    lo, hi = np.array(lo, float).reshape(-1, 2), np.array(hi, float).reshape(-1, 2)
    along = np.linspace(0.0, 1.0, _EDGE_SAMPLES)
    todo = np.arange(lo.shape[0])
    for _ in range(100):
        if todo.size == 0:
            return lo, hi
        low, high = lo[todo], hi[todo]
        span_x = low[:, :1] + along * (high[:, :1] - low[:, :1])  # (m, samples)
        span_y = low[:, 1:] + along * (high[:, 1:] - low[:, 1:])
        fixed = np.ones_like(span_x)
        # The four edges: x = lo_x, x = hi_x (y along), y = lo_y, y = hi_y (x along).
        x = np.stack([low[:, :1] * fixed, high[:, :1] * fixed, span_x, span_x], axis=1)
        y = np.stack([span_y, span_y, low[:, 1:] * fixed, high[:, 1:] * fixed], axis=1)
        distance = signed_distance_inside(A, b, path.to_world(x, y))  # (m, 4, samples)
        short = margin - distance.min(axis=2)  # per box and side: how far it must move in
        move = np.where(short > 1e-9, short + 1e-7, 0.0)
        low[:, 0] += move[:, 0]
        high[:, 0] -= move[:, 1]
        low[:, 1] += move[:, 2]
        high[:, 1] -= move[:, 3]
        lo[todo], hi[todo] = low, high
        if np.any(high - low < 0.0):
            break
        todo = todo[short.max(axis=1) > 1e-9]
    raise InvalidRequestError("the support polygon is too small for the ZMP safety margin")

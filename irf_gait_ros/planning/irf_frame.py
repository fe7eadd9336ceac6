"""The involute reference frame (IRF) and its exact map to and from the world (Sec. 4, Eqs 20-22).

Conventions (used throughout the package):

* World: the fixed frame ``world``, z up; the walk starts at ``origin`` heading ``heading0``.
* IRF: ``y`` is the arc length (m) travelled along the COM reference path, ``x`` (m) the lateral
  offset from that path, **positive to the right** of the walking direction, so that (x, y, z) is
  right-handed as in the paper (x lateral, y forward, z up).
* The reference path is a chain of arcs of piecewise-constant signed curvature ``kappa`` (1/m,
  positive = left turn, counter-clockwise), which is the paper's walk of "several movements across a
  constant radius" (Fig. 3). ``kappa = 0`` is a straight segment: the straight walk is the limit
  ``r_c -> inf`` of the same formulas, evaluated without a division by ``kappa``.

The paper's Eq 21-22 integrate the heading cycle by cycle and mix world and IRF symbols (see the
method notes). What the planner needs is the exact map: for an arc of radius ``r_c`` about a centre
``C`` the heading is ``alpha = alpha_0 + y / r_c`` and the world point is ``P(y) + x * e_right(alpha)``
with ``P`` the point of the path at arc length ``y``; this equals ``C + (r_c -/+ x) e_radial(alpha)``.
Integrating Eq 22 with a vanishing control period converges to it; we evaluate it in closed form.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.errors import InvalidRequestError

FloatArray = NDArray[np.float64]


def _arc_offsets(kappa: FloatArray | float, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Displacement along and across the start heading after arc length ``s`` at curvature ``kappa``.

    ``(sin(k s) / k, (1 - cos(k s)) / k)``, written with ``np.sinc`` so that ``k = 0`` gives the
    straight line ``(s, 0)`` exactly (no special case): ``sin(k s)/k = s sinc(k s / pi)`` and
    ``(1 - cos(k s))/k = 2 sin^2(k s / 2)/k = (k s^2 / 2) sinc^2(k s / (2 pi))``.
    """
    ks = kappa * s
    along = s * np.sinc(ks / np.pi)
    across = 0.5 * kappa * s * s * np.sinc(ks / (2.0 * np.pi)) ** 2
    return along, across


@kernel("UniTuple(f8, 4)(f8[:], f8[:], f8[:, :], f8[:], f8)")
def _frame_at(
    starts: FloatArray, kappas: FloatArray, seg_origin: FloatArray, seg_heading: FloatArray, y: float
) -> tuple[float, float, float, float]:
    """``ReferencePath.frame_at`` on the path's arrays: world point (m), heading (rad), curvature."""
    i = max(int(np.searchsorted(starts, y, side="right")) - 1, 0)
    kappa = kappas[i]
    s = y - starts[i]
    half = 0.5 * kappa * s
    # sin(k s)/k and (1 - cos(k s))/k = (k s^2 / 2) (sin(k s/2) / (k s/2))^2, exact at k = 0.
    along = s * (math.sin(2.0 * half) / (2.0 * half)) if half != 0.0 else s
    ratio = math.sin(half) / half if half != 0.0 else 1.0
    across = 0.5 * kappa * s * s * ratio * ratio
    h0 = seg_heading[i]
    c0, s0 = math.cos(h0), math.sin(h0)
    return (
        seg_origin[i, 0] + c0 * along - s0 * across,
        seg_origin[i, 1] + s0 * along + c0 * across,
        h0 + kappa * s,
        kappa,
    )


@kernel("UniTuple(f8, 2)(f8[:], f8[:], f8[:, :], f8[:], f8[:, :], f8[:, ::1])")
def _irf_state_to_world(
    starts: FloatArray, kappas: FloatArray, seg_origin: FloatArray, seg_heading: FloatArray,
    state_irf: FloatArray, out: FloatArray,
) -> tuple[float, float]:  # fmt: skip
    """``ReferencePath.irf_state_to_world`` on the path's arrays, into ``out`` (6, 2)."""
    (cx, vx, zx), (cy, vy, zy) = state_irf[0], state_irf[1]
    bx, by, alpha, kappa = _frame_at(starts, kappas, seg_origin, seg_heading, cy)
    ca, sa = math.cos(alpha), math.sin(alpha)
    forward = vy * (1.0 + kappa * cx)
    out[0, 0], out[0, 1], out[1, 0], out[1, 1], out[2, 0], out[2, 1] = cx, cy, vx, vy, zx, zy
    out[3, 0], out[3, 1] = bx + cx * sa, by - cx * ca
    out[4, 0], out[4, 1] = forward * ca + vx * sa, forward * sa - vx * ca
    zmp_x, zmp_y, alpha_zmp, _ = _frame_at(starts, kappas, seg_origin, seg_heading, zy)
    out[5, 0], out[5, 1] = zmp_x + zx * math.sin(alpha_zmp), zmp_y - zx * math.cos(alpha_zmp)
    return alpha, kappa


@dataclass(frozen=True)
class ReferencePath:
    """A chain of constant-curvature arcs, parametrised by arc length ``y`` (m) from the start.

    ``starts[i]`` is the arc length where segment ``i`` begins (``starts[0] == 0``), ``kappas[i]`` its
    signed curvature in 1/m. The last segment extends to infinity; negative ``y`` continues the first.
    """

    starts: FloatArray
    kappas: FloatArray
    origin: FloatArray  # world xy of the path at y = 0, m
    heading0: float  # world heading at y = 0, rad
    seg_origin: FloatArray  # (n, 2) world xy where each segment starts
    seg_heading: FloatArray  # (n,) world heading where each segment starts

    @classmethod
    def build(
        cls,
        starts: ArrayLike,
        kappas: ArrayLike,
        origin: ArrayLike = (0.0, 0.0),
        heading0: float = 0.0,
        extends: ReferencePath | None = None,
    ) -> ReferencePath:
        """The path of these segments from ``origin`` and ``heading0``. ``extends``: a path from
        the same start whose first segments these are (a walk changed from its next step on): their
        world starts are taken from it, not chained again (a long walk's path has hundreds)."""
        starts_a = np.asarray(starts, dtype=float).reshape(-1)
        kappas_a = np.asarray(kappas, dtype=float).reshape(-1)
        if starts_a.size == 0 or starts_a.size != kappas_a.size or starts_a[0] != 0.0:
            raise InvalidRequestError(
                "a reference path needs matching segment starts (from 0) and curvatures"
            )
        if np.any(np.diff(starts_a) <= 0) or not np.all(np.isfinite(kappas_a)):
            raise InvalidRequestError("reference path segments must be increasing with finite curvature")
        seg_origin = np.zeros((starts_a.size, 2))
        seg_heading = np.zeros(starts_a.size)
        point, heading = np.asarray(origin, dtype=float).copy(), float(heading0)
        first = 0
        if (
            extends is not None
            and np.array_equal(extends.origin, point)
            and extends.heading0 == float(heading0)
        ):
            count = min(extends.starts.size, starts_a.size)
            same = (extends.starts[:count] == starts_a[:count]) & (extends.kappas[:count] == kappas_a[:count])
            first = max(int(np.argmin(same)) if not same.all() else count, 1) - 1
            seg_origin[:first], seg_heading[:first] = extends.seg_origin[:first], extends.seg_heading[:first]
            point, heading = extends.seg_origin[first].copy(), float(extends.seg_heading[first])
        for i in range(first, starts_a.size):
            seg_origin[i], seg_heading[i] = point, heading
            if i + 1 < starts_a.size:
                length = starts_a[i + 1] - starts_a[i]
                along, across = _arc_offsets(kappas_a[i], np.asarray(length))
                c, s = np.cos(heading), np.sin(heading)
                point = point + np.array([c * along - s * across, s * along + c * across])
                heading = heading + kappas_a[i] * length
        return cls(starts_a, kappas_a, np.asarray(origin, float), float(heading0), seg_origin, seg_heading)

    @classmethod
    def constant(cls, kappa: float, origin: ArrayLike = (0.0, 0.0), heading0: float = 0.0) -> ReferencePath:
        """A single arc (or straight line for ``kappa = 0``) starting at ``origin``."""
        return cls.build([0.0], [kappa], origin, heading0)

    def segment(self, y: ArrayLike) -> NDArray[np.intp]:
        """Index of the segment that contains arc length ``y``."""
        if isinstance(y, float):  # the control loop's scalar calls: skip numpy's per-call overhead
            return np.intp(max(bisect.bisect_right(self.starts, y) - 1, 0))
        y = np.asarray(y, float)
        if self.starts.size == 1:  # one arc (np.clip's wrapper costs more than this whole look-up)
            return np.zeros(y.shape, np.intp)
        return np.maximum(np.searchsorted(self.starts, y, side="right") - 1, 0)

    def kappa(self, y: ArrayLike) -> FloatArray:
        """Signed curvature (1/m) at arc length ``y``."""
        return self.kappas[self.segment(y)]

    def heading(self, y: ArrayLike) -> FloatArray:
        """World heading ``alpha`` (rad) of the path at arc length ``y``: ``alpha_i + kappa_i (y - s_i)``."""
        y = np.asarray(y, float)
        i = self.segment(y)
        return self.seg_heading[i] + self.kappas[i] * (y - self.starts[i])

    def to_world(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """IRF ``(x, y)`` (m) to world ``(px, py)`` (m): ``P(y) + x e_right(alpha(y))``, shape (..., 2)."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        i = self.segment(y)
        s = y - self.starts[i]
        along, across = _arc_offsets(self.kappas[i], s)
        h0 = self.seg_heading[i]
        c0, s0 = np.cos(h0), np.sin(h0)
        alpha = h0 + self.kappas[i] * s
        px = self.seg_origin[i, 0] + c0 * along - s0 * across + x * np.sin(alpha)
        py = self.seg_origin[i, 1] + s0 * along + c0 * across - x * np.cos(alpha)
        return np.stack([px, py], axis=-1)

    def frame_at(self, y: float) -> tuple[float, float, float, float]:
        """The path at one arc length ``y`` (m), compiled (the control cycle's hot path, where numpy's
        per-call overhead was most of the cost): world point ``(px, py)`` (m), heading ``alpha``
        (rad) and curvature ``kappa`` (1/m). The same closed form as :meth:`to_world`."""
        return _frame_at(self.starts, self.kappas, self.seg_origin, self.seg_heading, float(y))

    def irf_state_to_world(self, state_irf: FloatArray) -> tuple[FloatArray, float, float]:
        """One IRF state ``(2, 3)`` (rows lateral, forward; columns ``(c, cdot, p)``) in both frames:
        (6, 2) rows COM, COM velocity and ZMP in the IRF (the state's columns), then the same in the
        world (m, m/s; :meth:`state_to_world` for the COM, the ZMP at its own arc length), and the
        heading (rad) and curvature (1/m) at the COM's arc length."""
        out = np.empty((6, 2))
        alpha, kappa = _irf_state_to_world(
            self.starts, self.kappas, self.seg_origin, self.seg_heading, np.asarray(state_irf, float), out
        )
        return out, alpha, kappa

    def state_to_world(
        self, x: float, y: float, xdot: float, ydot: float
    ) -> tuple[float, float, float, float, float, float]:
        """Scalar :meth:`to_world` and :meth:`velocity_to_world` of one IRF state: world point and
        velocity (m, m/s), heading and curvature at ``y``: ``(px, py, vx, vy, alpha, kappa)``."""
        bx, by, alpha, kappa = self.frame_at(y)
        ca, sa = math.cos(alpha), math.sin(alpha)
        forward = ydot * (1.0 + kappa * x)
        return bx + x * sa, by - x * ca, forward * ca + xdot * sa, forward * sa - xdot * ca, alpha, kappa

    def velocity_to_world(self, x: ArrayLike, y: ArrayLike, xdot: ArrayLike, ydot: ArrayLike) -> FloatArray:
        """IRF velocities (m/s) at ``(x, y)`` to the world velocity (m/s), the exact time derivative.

        ``d/dt [P(y) + x e_r(alpha)] = ydot (1 + kappa x) t(alpha) + xdot e_r(alpha)`` with ``t`` the
        heading direction and ``e_r = (sin alpha, -cos alpha)``: Eq 22 without its time step.
        """
        x, y, xdot, ydot = (np.asarray(v, float) for v in (x, y, xdot, ydot))
        alpha, kappa = self.heading(y), self.kappa(y)
        forward = ydot * (1.0 + kappa * x)
        return np.stack(
            [forward * np.cos(alpha) + xdot * np.sin(alpha), forward * np.sin(alpha) - xdot * np.cos(alpha)],
            axis=-1,
        )

    def velocity_to_irf(self, x: ArrayLike, y: ArrayLike, velocity: ArrayLike) -> FloatArray:
        """World velocity (..., 2) at IRF ``(x, y)`` to IRF ``(xdot, ydot)``; inverse of velocity_to_world."""
        x, y, v = np.asarray(x, float), np.asarray(y, float), np.asarray(velocity, float)
        alpha, kappa = self.heading(y), self.kappa(y)
        along = v[..., 0] * np.cos(alpha) + v[..., 1] * np.sin(alpha)
        xdot = v[..., 0] * np.sin(alpha) - v[..., 1] * np.cos(alpha)
        return np.stack([xdot, along / (1.0 + kappa * x)], axis=-1)

    def to_irf(self, p: ArrayLike, y_hint: ArrayLike, iterations: int = 8) -> FloatArray:
        """World ``p`` (..., 2) to IRF ``(x, y)`` (..., 2), the inverse of :meth:`to_world`.

        Newton's method on ``f(y) = (p - P(y)) . t(y) = 0`` from ``y_hint`` (the branch nearest to the
        hint is taken, which unwraps turns beyond 2 pi); then ``x = (p - P(y)) . e_r(y)``. The same
        iteration serves ``kappa = 0`` (one step is exact). Points at or beyond a turn's centre have
        no IRF coordinates and raise InvalidRequestError.
        """
        p = np.asarray(p, float)
        y = np.array(np.broadcast_to(np.asarray(y_hint, float), p.shape[:-1]), dtype=float)
        for _ in range(iterations):
            base = self.to_world(0.0, y)
            alpha, kappa = self.heading(y), self.kappa(y)
            d = p - base
            tangent = np.stack([np.cos(alpha), np.sin(alpha)], axis=-1)
            x = d[..., 0] * np.sin(alpha) - d[..., 1] * np.cos(alpha)
            f = np.sum(d * tangent, axis=-1)
            slope = 1.0 + kappa * x  # -f'(y): the radius ratio (r_c + x) / r_c, signed
            if np.any(slope <= 1e-9):
                raise InvalidRequestError("point lies at or beyond the turn centre: no IRF coordinates")
            y = y + f / slope
        base = self.to_world(0.0, y)
        alpha = self.heading(y)
        d = p - base
        x = d[..., 0] * np.sin(alpha) - d[..., 1] * np.cos(alpha)
        return np.stack([x, y], axis=-1)

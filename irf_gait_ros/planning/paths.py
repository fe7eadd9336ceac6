"""Walking along any smooth path: waypoints -> a curvature profile -> the IRF's chain of arcs.

The paper turns on one radius, or on "several movements across a constant radius" (Fig. 3). A path
given as waypoints (world, m) is that, taken to the limit:

1. the waypoints are smoothed by a cubic smoothing spline in each coordinate over their chord length
   (``scipy.interpolate.make_smoothing_spline``, its penalty chosen by generalised cross-validation),
   so the path has a continuous tangent and curvature whatever the waypoints' spacing and noise;
2. the spline is cut into pieces of ``SEGMENT_M`` of arc length, and each piece becomes an arc whose
   curvature is the piece's heading change over its length (rad/m), so the arcs' chain
   (``ReferencePath``) has the spline's heading at every cut and the COM path follows it exactly;
3. the IRF is that chain: ``y`` the arc length, ``x`` the lateral offset. Footsteps are laid out on
   it as on a circle (``footsteps._assemble``); each foot's yaw is the path's heading at its ``y``;
   the centrifugal shift of Eq 7 takes the local curvature (``FootstepPlan.kappa_ref``). Left turns,
   right turns and straight pieces go in one walk, with no stop in between.

The whole path is walked with one step length: the one asked for, shortened where the path's
tightest turn needs it (the hip yaw turns at most ``MAX_TURN_PER_STEP_RAD`` per step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_smoothing_spline

from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.irf_frame import ReferencePath

FloatArray = NDArray[np.float64]

SEGMENT_M = 0.05  # arc length of each constant-curvature piece (m): 1/7 of a 0.33 m step
SAMPLE_M = 0.005  # the spline is evaluated this finely to measure its arc length (m)
MIN_WAYPOINT_GAP_M = 1e-3  # waypoints closer than this to the previous one are repeats
START_TOLERANCE_M = 0.05  # a path starting farther than this from the robot starts at the robot
MAX_START_TURN_RAD = 0.35  # a path may start this far off the robot's heading (blended over BLEND_M)
BLEND_M = 0.33  # the path's heading is blended from the robot's over this first stretch (m)


@dataclass(frozen=True)
class SmoothPath:
    """A path as the planner walks it: the chain of arcs and its length."""

    reference: ReferencePath
    length_m: float

    @property
    def max_curvature(self) -> float:
        """The largest |curvature| (1/m) along the path."""
        return float(np.max(np.abs(self.reference.kappas)))

    def points(self, spacing_m: float = 0.02) -> FloatArray:
        """World points of the path every ``spacing_m`` (m), (n, 2)."""
        y = np.linspace(0.0, self.length_m, max(2, round(self.length_m / spacing_m) + 1))
        return self.reference.to_world(np.zeros_like(y), y)


def smooth_path(
    waypoints: ArrayLike, start: ArrayLike | None = None, heading: float | None = None
) -> SmoothPath:
    """The smoothed path through ``waypoints`` ((n, 2), world, m), from ``start`` (the robot's
    position) when the first waypoint is farther than ``START_TOLERANCE_M`` from it. With the
    robot's ``heading`` (rad) the path leaves along it: the difference, at most
    ``MAX_START_TURN_RAD``, is blended out over the first ``BLEND_M``."""
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise InvalidRequestError(
            f"a path is a list of (x, y) waypoints, got an array of shape {points.shape}"
        )
    if not np.all(np.isfinite(points)):
        raise InvalidRequestError("a path waypoint is not finite")
    if (
        start is not None
        and points.size
        and np.linalg.norm(points[0] - np.asarray(start, float)[:2]) > START_TOLERANCE_M
    ):
        points = np.vstack([np.asarray(start, float)[:2], points])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > MIN_WAYPOINT_GAP_M])
    points = points[keep]
    if len(points) < 2:
        raise InvalidRequestError("a path needs at least two distinct waypoints")
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    if len(points) < 5:  # too few for a smoothing spline: the polyline's straight pieces, joined
        return _from_samples(_polyline(points, chord), heading)
    splines = [make_smoothing_spline(chord, points[:, k]) for k in range(2)]
    u = np.linspace(0.0, chord[-1], max(16, round(chord[-1] / SAMPLE_M) + 1))
    return _from_samples(np.stack([s(u) for s in splines], axis=1), heading)


def _polyline(points: FloatArray, chord: FloatArray) -> FloatArray:
    u = np.linspace(0.0, chord[-1], max(16, round(chord[-1] / SAMPLE_M) + 1))
    return np.stack([np.interp(u, chord, points[:, k]) for k in range(2)], axis=1)


def _from_samples(samples: FloatArray, start_heading: float | None = None) -> SmoothPath:
    """The chain of arcs through densely sampled path points: pieces of ``SEGMENT_M`` whose
    curvature is their heading change over their length (from ``start_heading``, blended)."""
    steps = np.diff(samples, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    keep = lengths > 1e-9
    steps, lengths = steps[keep], lengths[keep]
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    heading = np.unwrap(np.arctan2(steps[:, 1], steps[:, 0]))
    heading_at = np.concatenate([[heading[0]], 0.5 * (heading[:-1] + heading[1:]), [heading[-1]]])
    total = float(s[-1])
    pieces = max(1, math.ceil(total / SEGMENT_M))
    cuts = np.linspace(0.0, total, pieces + 1)
    headings = np.interp(cuts, s, heading_at)
    if start_heading is not None:
        off = float(np.angle(np.exp(1j * (start_heading - headings[0]))))
        if abs(off) > MAX_START_TURN_RAD:
            raise InvalidRequestError(
                f"the path leaves {abs(off):.2f} rad off the robot's heading (at most "
                f"{MAX_START_TURN_RAD} rad): turn towards it first"
            )
        headings = headings + off * np.clip(1.0 - cuts / BLEND_M, 0.0, 1.0)
    kappas = np.diff(headings) / np.diff(cuts)
    reference = ReferencePath.build(cuts[:-1], kappas, samples[0], float(headings[0]))
    return SmoothPath(reference, total)

"""Footsteps on concentric arcs, swing-foot trajectories and the AZR timeline (Sec. 3.2, Eqs 19-20).

The walk is laid out in the IRF, where a turn is a straight walk: foothold ``k`` lands at arc length
``y_k = k D`` (``D`` = COM arc per step) with the left foot at ``x = -w_hip/2`` and the right foot at
``x = +w_hip/2``. Mapped to the world, the feet lie on the arcs of radii ``r`` and ``r + w_hip``
around the turn centre with the COM path at ``r_c = r + w_hip/2`` (Eq 20); the yaw of each foot is the
path heading at its ``y``, so it grows by ``D / r_c`` per step, and each foot's step is the arc
``theta * (its radius)`` (Eq 19). The swing foot keeps its ``x`` and moves along ``y`` by a clamped
cubic spline (zero velocity at lift-off and touch-down), i.e. it follows its arc in the world with
the turning angle interpolated by a cubic spline. A straight walk is ``kappa = 0`` of the same code.

Timing: a standstill in double support (``start_duration_s``), then ``steps`` steps of single
support ``(1 - ds) T`` and double support ``ds T``; the last step brings the feet side by side; then a
final double support (``end_duration_s``). The turning-side foot swings first, so a left turn is the
mirror image of a right turn.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
import mmap
import operator
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from irf_gait_ros.config import Config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.azr import convex_polygon, fit_irf_box, fit_irf_boxes, foot_rectangle, halfplanes
from irf_gait_ros.planning.irf_frame import ReferencePath
from irf_gait_ros.planning.paths import smooth_path
from irf_gait_ros.planning.request import WalkRequest

FloatArray = NDArray[np.float64]
Scalars = FloatArray | float

SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT = 0, 1, 2
SUPPORT_NAMES = {SUPPORT_DOUBLE: "double", SUPPORT_LEFT: "left", SUPPORT_RIGHT: "right"}


def stance_side(support: int) -> str | None:
    """The side carrying the robot in single support (None in double support)."""
    return {SUPPORT_LEFT: "left", SUPPORT_RIGHT: "right"}.get(support)


_SIDE_SIGN = {"left": -1.0, "right": 1.0}  # IRF x of a foot is sign * w_hip / 2 (x points right)
MAX_TURN_PER_STEP_RAD = 0.7  # hip-yaw travel per step (Fig. 15); beyond it the feet collide and slip
# Not in the paper: how near two soles may come, m. Standing side by side they are 1 cm apart (hip
# width 0.15 m, soles 0.14 m wide); turned against each other (on arcs, in place) their corners come
# nearer, and the stance widens where they would come nearer than half that.
SOLE_CLEARANCE_M = 0.005


@dataclass(frozen=True)
class Foothold:
    """One placement of a foot: IRF position, world pose, and the time span it is on the ground."""

    side: str
    x_irf: float
    y_irf: float
    x: float
    y: float
    yaw: float
    t_start: float
    t_end: float
    # Where the foot is in the walk's own terms: the COM path's arc length ``progress`` (m) of the
    # body it belongs to, the body's heading offset ``phi`` (rad: the path heading minus the body
    # heading, the walk angle), and the sole's place in that body frame (``fwd_m`` ahead, ``left_m``
    # to the left, m). ``x_irf, y_irf`` follow (``irf_of``) and ``yaw`` is ``heading(progress) - phi``.
    progress: float = 0.0
    phi: float = 0.0
    fwd_m: float = 0.0
    left_m: float = 0.0

    def __reduce__(self) -> tuple:
        # Its fields as a tuple: a quarter less time to pickle than a dataclass's default, which the
        # caller pays for every request to the planning worker (a walk in transit lists every
        # foothold since its start); unpickling is a third slower, the worker's side (the answers
        # carry their new footholds only: ``FootstepPlan.shares``). Measured on 100 footholds and
        # swings: 0.38 against 0.50 ms to pickle, 0.79 against 0.59 ms to unpickle.
        return Foothold, _FOOTHOLD_FIELDS(self)

    def beside(self, other: Foothold) -> bool:
        """The two feet of one body pose (side by side in its frame), not one ahead of the other."""
        return abs(self.progress - other.progress) <= 1e-9 and abs(self.phi - other.phi) <= 1e-9


# Above this size a timeline's zeros are pages the kernel maps on first touch (``timeline_zeros``).
LAZY_ZEROS_BYTES = 1 << 18


def timeline_zeros(shape: tuple[int, ...], dtype: np.dtype | type = np.float64) -> np.ndarray:
    """Zeros of ``shape`` for a walk's per-sample array of which only the rows from some sample on
    are written and read (a plan from another process: ``_Rows``, ``FootstepPlan._rows_from``).

    A walk's timeline is as long as the walk is old (a 4-minute ``cmd_vel`` walk: 60,000 rows), and
    a change made every such array again: ``np.zeros`` takes them from the heap, where they are
    cleared whole (memset), so a change cost 2.4 ms in the planner node after a minute and 4.6 after
    four. An anonymous mapping (``mmap``) is zeros the kernel gives page by page as they are first
    touched: the rows before the ones held cost nothing, whatever the walk's age."""
    nbytes = math.prod(shape) * np.dtype(dtype).itemsize  # math's: np.prod costs 7 us a call
    if nbytes < LAZY_ZEROS_BYTES:
        return np.zeros(shape, dtype)
    return np.frombuffer(mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS), dtype).reshape(
        shape
    )


@dataclass(frozen=True)
class _Rows:
    """An array's rows from ``first`` on, for a pickle (``FootstepPlan.in_transit``): the rows up
    to the last one that differs from the array's last row, and how many rows there are in all
    (a plan's padding past the walk's end, standing still, is half its rows ahead: the same row)."""

    rows: int
    first: int
    held: np.ndarray  # rows ``first`` .. ``first + len(held) - 1``; the last one repeats to the end

    @classmethod
    def of(cls, array: np.ndarray, first: int) -> _Rows:
        tail = array[first:]
        if tail.shape[0] == 0:
            return cls(array.shape[0], first, tail)
        differs = np.flatnonzero(np.any((tail != tail[-1]).reshape(tail.shape[0], -1), axis=1))
        last = int(differs[-1]) + 1 if differs.size else 0
        return cls(array.shape[0], first, tail[: last + 1].copy())

    def array(self) -> np.ndarray:
        out = timeline_zeros((self.rows, *self.held.shape[1:]), self.held.dtype)
        count = self.held.shape[0]
        out[self.first : self.first + count] = self.held
        if count:
            out[self.first + count :] = self.held[-1]
        return out


def _common_start(a: list, b: list) -> int:
    """How many of the first items of ``a`` and ``b`` are the same."""
    count = 0
    for x, y in zip(a, b, strict=False):
        if x is not y and x != y:
            break
        count += 1
    return count


def _rows_of_dataclass(value: object, first: int) -> object:
    """A dataclass of per-sample arrays (momentum.py's shift) with each as its rows from ``first``."""
    arrays = {f.name: _Rows.of(getattr(value, f.name), first) for f in dataclasses.fields(value)}
    return dataclasses.replace(value, **arrays)


def _arrays_of_dataclass(value: object) -> object:
    arrays = {f.name: getattr(value, f.name).array() for f in dataclasses.fields(value)}
    return dataclasses.replace(value, **arrays)


_FOOTHOLD_FIELDS = operator.attrgetter(*(f.name for f in dataclasses.fields(Foothold)))


def irf_of(progress: Scalars, phi: Scalars, fwd: Scalars, left: Scalars) -> tuple[Scalars, Scalars]:
    """IRF ``(x, y)`` (m) of a sole ``fwd`` ahead and ``left`` to the left (m) of the body at arc length
    ``progress`` (m) whose heading is the path's minus ``phi`` (rad). The body's forward axis is
    ``(sin phi, cos phi)`` in the IRF (x right, y along the path) and its left axis ``(-cos phi,
    sin phi)``; at ``phi = 0`` this is ``(-left, progress)`` exactly, the paper's layout."""
    sin, cos = np.sin(phi), np.cos(phi)
    return fwd * sin - left * cos, progress + fwd * cos + left * sin


@dataclass(frozen=True)
class Swing:
    """A single-support phase: ``side`` swings from foothold ``from_index`` to ``to_index``."""

    side: str
    t_start: float
    t_end: float
    from_index: int
    to_index: int
    group: int = 0  # swings planned by one command share a group (and a reference speed)

    def __reduce__(self) -> tuple:
        return Swing, (self.side, self.t_start, self.t_end, self.from_index, self.to_index, self.group)


@dataclass
class FootstepPlan:
    """Footholds, swings and the per-control-cycle AZR and reference timeline of one walk."""

    config: Config
    request: WalkRequest  # the latest request this plan walks (earlier ones may have started it)
    path: ReferencePath
    footholds: list[Foothold]
    swings: list[Swing]
    duration_s: float
    dt: float
    # Timeline on the control grid t_i = i dt, extended past the end for the horizon and the tail.
    support: NDArray[np.int8]
    zmp_lo: FloatArray  # (n, 2) IRF box lower corner (x, y), m
    zmp_hi: FloatArray  # (n, 2) IRF box upper corner, m
    zmp_ref: FloatArray  # (n, 2) IRF reference ZMP (box centre), m
    vel_ref: FloatArray  # (n, 2) IRF reference COM velocity (x: 0, y: average forward speed), m/s
    kappa_ref: FloatArray  # (n,) path curvature at the reference ZMP's arc length, 1/m
    _splines: dict[tuple[int, int], tuple[CubicSpline, CubicSpline, CubicSpline | None]] = field(
        default_factory=dict, repr=False
    )
    # Both feet over the whole timeline (position, yaw, phi), made at the first foot_at.
    _feet: dict[str, tuple[FloatArray, FloatArray, FloatArray]] | None = field(default=None, repr=False)
    _swing_ends: list[float] | None = field(default=None, repr=False)
    # The legs' ZMP shift along the plan and the configuration it was made with (momentum.py): each
    # planner of these footsteps (a walk is checked ahead by one, then walked by another) reads it.
    _leg_momentum: tuple[object, object] | None = field(default=None, repr=False)
    # A changed walk's: the plan it changes had this one (``_leg_momentum``), the same before this
    # sample; momentum.py computes the rest only.
    _momentum_before: tuple[tuple[object, object], int] | None = field(default=None, repr=False)
    # The AZR's key frames (time, footholds whose box it is): ``step_shift`` moves a foothold's
    # share of the box along them.
    box_keys: list[tuple[float, tuple[int, ...]]] = field(default_factory=list, repr=False)
    # The AZR boxes fitted per foothold (``("foot", i)``) and pair (``("pair" | "middle", i, j)``):
    # a change of the walk (``replan_footsteps``) takes those of the footholds it keeps.
    _boxes: dict[tuple, tuple[FloatArray, FloatArray]] = field(default_factory=dict, repr=False)
    # The double supports' moving boxes, fitted again per support polygon (``_fill_boxes``), by
    # what they are made of: the next change takes those its window shares.
    _refits: dict[tuple, tuple[FloatArray, FloatArray]] = field(default_factory=dict, repr=False)
    # Per-sample arrays the planners of this plan derive from it (the MPC's tail integrals), by
    # what they are: made once for the plan (a walk is checked ahead by one planner and walked by
    # another, in another process too).
    _derived: dict[tuple, np.ndarray] = field(default_factory=dict, repr=False)
    # The timeline's rows before this sample are not held (zeros): the plan came from another
    # process without them (``in_transit``), or was changed from one that did (``_assemble``).
    _rows_from: int = field(default=0, repr=False)
    # Set on a copy in transit (``shares``): how many of its first footholds, swings and AZR key
    # frames are those of the walk it was planned from; its pickle carries the rest (``join``).
    _shared: tuple[int, int, int] | None = field(default=None, repr=False)
    # Set on a plan that came back from the planning worker (``planning/worker.py``): which worker
    # and which of its answers it is, so that a change of it names it to that worker instead of
    # sending it (the worker keeps the plans it answered). Never pickled.
    kept_as: tuple[int, int] | None = field(default=None, repr=False, compare=False)

    # The per-sample arrays a copy in transit carries from ``_rows_from`` on only.
    _PER_SAMPLE = ("support", "zmp_lo", "zmp_hi", "zmp_ref", "vel_ref", "kappa_ref")

    def made_once(self, key: tuple, make: Callable[[], np.ndarray]) -> np.ndarray:
        """The per-sample array ``key`` derived from this plan, made by ``make`` the first time."""
        if key not in self._derived:
            self._derived[key] = make()
        return self._derived[key]

    def in_transit(self, rows_from: int, present: int | None = None, caches: bool = True) -> FootstepPlan:
        """A copy of this plan to send to another process (the planning worker, and its answer
        back) whose pickle carries the timeline from sample ``rows_from`` on only, and the boxes and
        swing splines of the footholds still on the ground at sample ``present`` (by default
        ``rows_from``): a walk's past grows with its age (5 MB after a minute). What a change reads
        of the walk it changes is its footholds, boxes and splines (its own timeline it makes from
        its present on: ``_assemble``), so a walk sent to be changed carries no rows; a plan sent
        back to be walked carries them from ``rows_read_from`` of its present on. Unpickled, the rows
        before ``rows_from`` are zeros. ``caches`` False: without the boxes, refits and splines
        at all, which only a change of the walk reads and makes again where they are missing (the
        same, to the bit): a plan the planning worker sends back to be walked, whose next change it
        plans from its own copy (``worker._Kept``); their unpickling was a third of the answer's.
        The plan itself is not changed."""
        # A shallow copy (not copy.copy: that goes through __getstate__, which cuts the rows).
        twin = object.__new__(FootstepPlan)
        twin.__dict__.update(self.__dict__)
        twin._rows_from = max(min(int(rows_from), self.support.size), self._rows_from)
        if not caches:
            twin._boxes, twin._refits, twin._splines = {}, {}, {}
            return twin
        t_from = (twin._rows_from if present is None else present) * self.dt - 1e-9
        gone = {i for i, f in enumerate(self.footholds) if f.t_end < t_from}
        twin._boxes = {key: box for key, box in self._boxes.items() if gone.isdisjoint(key[1:])}
        twin._splines = {key: spline for key, spline in self._splines.items() if key[1] not in gone}
        return twin

    def shares(self, base: FootstepPlan) -> FootstepPlan:
        """This copy in transit (``in_transit``) without, in its pickle, the footholds, swings and
        key frames it has from the start in common with ``base``, the plan of the walk it changes
        (every one since the walk started: a minute's walk has a hundred), which the process it goes
        to has: ``join`` there puts them back from its own."""
        self._shared = (
            _common_start(self.footholds, base.footholds),
            _common_start(self.swings, base.swings),
            _common_start(self.box_keys, base.box_keys),
        )
        return self

    def join(self, base: FootstepPlan) -> None:
        """Put back what ``shares`` left out of the pickle, from ``base`` (this process's plan of
        the walk that was changed)."""
        if self._shared is not None:
            footholds, swings, keys = self._shared
            self.footholds = base.footholds[:footholds] + self.footholds
            ends = [sw.t_end for sw in self.swings]
            self.swings = base.swings[:swings] + self.swings
            self.box_keys = base.box_keys[:keys] + self.box_keys
            self._shared = None
            # The swings' ends too (``swings_ended``, at the first cycle: as many as the walk's
            # steps), when the shared ones are still first in time (one swing at a time: always).
            known = base._swing_ends
            if known is not None and len(known) >= swings:
                ends = sorted(ends)
                if not (swings and ends) or known[swings - 1] <= ends[0]:
                    self._swing_ends = known[:swings] + ends

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["kept_as"] = None  # a name for the process that holds it, not for the one it goes to
        if state.get("_shared") is not None:
            footholds, swings, keys = state["_shared"]
            state["footholds"] = state["footholds"][footholds:]
            state["swings"] = state["swings"][swings:]
            state["box_keys"] = state["box_keys"][keys:]
            state["_swing_ends"] = None  # made again by ``join``, from the shared swings' own
        cut = state.get("_rows_from", 0)
        if cut:
            for name in self._PER_SAMPLE:
                state[name] = _Rows.of(state[name], cut)
            if state["_feet"] is not None:
                state["_feet"] = {
                    side: tuple(_Rows.of(a, cut) for a in arrays) for side, arrays in state["_feet"].items()
                }
            state["_derived"] = {key: _Rows.of(a, cut) for key, a in state["_derived"].items()}
            if state["_leg_momentum"] is not None:
                config, shift = state["_leg_momentum"]
                state["_leg_momentum"] = (config, _rows_of_dataclass(shift, cut))
            if state["_momentum_before"] is not None:
                (config, shift), first = state["_momentum_before"]
                state["_momentum_before"] = ((config, _rows_of_dataclass(shift, cut)), first)
        return state

    def __setstate__(self, state: dict) -> None:
        if state.get("_rows_from", 0):
            for name in self._PER_SAMPLE:
                state[name] = state[name].array()
            if state["_feet"] is not None:
                state["_feet"] = {
                    side: tuple(a.array() for a in arrays) for side, arrays in state["_feet"].items()
                }
            state["_derived"] = {key: a.array() for key, a in state["_derived"].items()}
            if state["_leg_momentum"] is not None:
                config, shift = state["_leg_momentum"]
                state["_leg_momentum"] = (config, _arrays_of_dataclass(shift))
            if state["_momentum_before"] is not None:
                (config, shift), first = state["_momentum_before"]
                state["_momentum_before"] = ((config, _arrays_of_dataclass(shift)), first)
        self.__dict__.update(state)

    @property
    def samples(self) -> int:
        """Number of control cycles of the walk itself (without the padding)."""
        return round(self.duration_s / self.dt) + 1

    def index(self, t: float) -> int:
        return round(t / self.dt)

    def on_ground(self, t: float) -> list[Foothold]:
        """Footholds in contact at time ``t`` (touch-down and lift-off instants count as contact)."""
        eps = 1e-9
        return [f for f in self.footholds if f.t_start - eps <= t <= f.t_end + eps]

    def support_polygon(self, t: float) -> FloatArray:
        """World support polygon (counter-clockwise vertices) at time ``t``."""
        return self._polygon_of(self.on_ground(t))

    def _polygon_of(self, footholds: list[Foothold]) -> FloatArray:
        sole = self.config.robot
        corners = [
            foot_rectangle((f.x, f.y), f.yaw, sole.foot_length_m, sole.foot_width_m) for f in footholds
        ]
        return convex_polygon(np.concatenate(corners))

    def _swing_splines(self, swing: Swing) -> tuple[CubicSpline, CubicSpline, CubicSpline | None]:
        """Clamped cubics of the swing's arc length and height over its duration and, when the
        foot turns or moves in the body frame (sideways and in-place walks), of its ``(phi, fwd,
        left)`` (None when they stay: the paper's walk). Built once."""
        key = (swing.from_index, swing.to_index)
        if key not in self._splines:
            a, b = self.footholds[swing.from_index], self.footholds[swing.to_index]
            length = swing.t_end - swing.t_start
            apex = self.config.gait.swing_height_m
            start, stop = (a.phi, a.fwd_m, a.left_m), (b.phi, b.fwd_m, b.left_m)
            self._splines[key] = (
                CubicSpline([0.0, length], [a.progress, b.progress], bc_type="clamped"),
                CubicSpline([0.0, length / 2, length], [0.0, apex, 0.0], bc_type="clamped"),
                None if start == stop else CubicSpline([0.0, length], [start, stop], bc_type="clamped"),
            )
        return self._splines[key]

    def _swing_pose(self, swing: Swing, tau: FloatArray | float):
        """World sole centre (x, y), height and yaw of ``swing`` at ``tau`` s after its lift-off."""
        a = self.footholds[swing.from_index]
        along, height, turn = self._swing_splines(swing)
        progress = along(tau)
        if turn is None:
            phi, fwd, left = a.phi, a.fwd_m, a.left_m
        else:
            pose = turn(tau)
            phi, fwd, left = pose[..., 0], pose[..., 1], pose[..., 2]
        x, y = irf_of(progress, phi, fwd, left)
        return self.path.to_world(x, y), height(tau), self.path.heading(progress) - phi, phi

    def foot_state(self, side: str, t: float) -> tuple[FloatArray, float]:
        """World sole-centre position (x, y, z) and yaw of foot ``side`` at time ``t``."""
        for swing in self.swings:
            if swing.side == side and swing.t_start < t < swing.t_end:
                xy, z, yaw, _ = self._swing_pose(swing, t - swing.t_start)
                return np.array([xy[0], xy[1], float(z)]), float(yaw)
        latest = [f for f in self.footholds if f.side == side and f.t_start <= t + 1e-9]
        f = latest[-1]
        return np.array([f.x, f.y, 0.0]), f.yaw

    def _trajectories(self) -> dict[str, tuple[FloatArray, FloatArray, FloatArray]]:
        if self._feet is None:
            self._feet = {s: self._foot_trajectory(s) for s in ("left", "right")}
        return self._feet

    def foot_at(self, side: str, k: int) -> tuple[FloatArray, float]:
        """:meth:`foot_state` at timeline sample ``k`` (time ``k dt``), from the whole walk's
        :meth:`foot_trajectory`, made once: what the control cycle asks each period."""
        position, yaw, _ = self._trajectories()[side]
        k = min(k, yaw.size - 1)
        return position[k].copy(), float(yaw[k])

    def body_offsets(self) -> FloatArray:
        """:meth:`body_offset_at` at every timeline sample (rad)."""
        feet = self._trajectories()
        return 0.5 * (feet["left"][2] + feet["right"][2])

    def body_offset_at(self, k: int) -> float:
        """The body's heading offset (rad, path heading minus body heading) at sample ``k``: the
        mean of the two feet's. 0 on the paper's walks; the walk angle sideways and backward; in
        place it turns the torso with the feet."""
        feet = self._trajectories()
        k = min(k, feet["left"][2].size - 1)
        return 0.5 * (float(feet["left"][2][k]) + float(feet["right"][2][k]))

    def swings_ended(self, t: float) -> int:
        """How many swings have ended by time ``t`` (s)."""
        if self._swing_ends is None:
            self._swing_ends = sorted(sw.t_end for sw in self.swings)
        return bisect.bisect_right(self._swing_ends, t + 1e-9)

    def foot_trajectory(self, side: str) -> tuple[FloatArray, FloatArray]:
        """:meth:`foot_state` at every timeline sample ``i dt`` (the padding included): positions
        (n, 3) and yaws (n,)."""
        position, yaw, _ = self._trajectories()[side]
        return position, yaw

    def _foot_trajectory(
        self, side: str, first: int = 0, before: tuple[FloatArray, FloatArray, FloatArray] | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Positions (n, 3), yaws (n,) and heading offsets ``phi`` (n,) of foot ``side``: from
        sample ``first`` on, and before it ``before``'s (the walk this one changes, the same there)."""
        t = np.arange(first, self.support.size) * self.dt
        n = self.support.size
        position, yaw, phi = np.zeros((n, 3)), np.zeros(n), np.zeros(n)
        if before is not None:
            position[:first], yaw[:first], phi[:first] = (a[:first] for a in before)
        t_from = first * self.dt - 1e-9
        # Each foothold from its start (``t + 1e-9 >= t_start``) until the next one's: slices of the
        # sorted timeline, so a walk of any length costs one pass.
        held = sorted((f for f in self.footholds if f.side == side), key=lambda f: f.t_start)
        starts = np.fromiter((f.t_start for f in held), float, len(held)) - 1e-9
        firsts = [*np.searchsorted(t, starts, side="left").tolist(), t.size]
        for f, start, until in zip(held, firsts[:-1], firsts[1:], strict=True):
            if until > start:
                rows = slice(first + start, first + until)
                position[rows, :2] = (f.x, f.y)
                yaw[rows] = f.yaw
                phi[rows] = f.phi
        for swing in self.swings:
            if swing.side != side or swing.t_end < t_from:
                continue
            # The samples strictly inside the swing (t_start < t < t_end).
            inside = slice(
                int(np.searchsorted(t, swing.t_start, side="right")),
                int(np.searchsorted(t, swing.t_end, side="left")),
            )
            if inside.stop <= inside.start:
                continue
            xy, z, yaws, phis = self._swing_pose(swing, t[inside] - swing.t_start)
            rows = slice(first + inside.start, first + inside.stop)
            position[rows, :2] = xy
            position[rows, 2] = z
            yaw[rows] = yaws
            phi[rows] = phis
        return position, yaw, phi


def _check_request(request: WalkRequest, config: Config) -> None:
    robot = config.robot
    if request.in_place and 2.0 * abs(request.turn_in_place_rad) > MAX_TURN_PER_STEP_RAD + 1e-9:
        raise InvalidRequestError(
            f"turning in place by {abs(request.turn_in_place_rad):.2f} rad per step opens the feet by "
            f"{2 * abs(request.turn_in_place_rad):.2f} rad; the hip yaw allows {MAX_TURN_PER_STEP_RAD} rad"
        )
    if math.isinf(request.radius_m):
        return
    if request.radius_m <= min_radius_m(config):
        raise InvalidRequestError(
            f"radius {request.radius_m:g} m is too tight for the feet: the inner sole would cross the "
            f"turn centre (needs > {min_radius_m(config):g} m)"
        )
    shift = request.speed_mps**2 * robot.com_height_m / (robot.gravity_mps2 * request.radius_m)
    if shift > config.mpc.com_lateral_limit_m:
        raise InvalidRequestError(
            f"{request.speed_mps:.2f} m/s at radius {request.radius_m:g} m needs the COM {shift:.2f} m "
            "inside the ZMP "
            f"(v^2 h / (g r)); the legs allow {config.mpc.com_lateral_limit_m:g} m: the support polygon "
            "cannot carry this speed"
        )
    turn = request.step_length_m / request.radius_m
    if turn > MAX_TURN_PER_STEP_RAD + 1e-9:  # fit_step_length shortens the steps before this
        raise InvalidRequestError(
            f"radius {request.radius_m:g} m turns {turn:.2f} rad per step at step length "
            f"{request.step_length_m:g} m; the hip yaw allows {MAX_TURN_PER_STEP_RAD} rad"
        )


def fit_step_length(request: WalkRequest, config: Config) -> WalkRequest:
    """``request`` with steps short enough for its turn: a step turns the feet by ``D / r_c`` (rad),
    which the hip yaw limits to ``MAX_TURN_PER_STEP_RAD``; a tighter turn is walked with
    ``D = MAX_TURN_PER_STEP_RAD r_c`` (rounded down to the mm), at the same step time (so slower).
    The radius itself is checked after (``_check_request``: above ``min_radius_m``)."""
    if math.isinf(request.radius_m) or request.radius_m <= min_radius_m(config):
        return request
    longest = math.floor(MAX_TURN_PER_STEP_RAD * request.radius_m * 1000.0) / 1000.0
    if request.step_length_m <= longest:
        return request
    return dataclasses.replace(request, step_length_m=longest)


def min_radius_m(config: Config) -> float:
    """The tightest COM radius (m): the inner sole's inner edge stays off the turn centre."""
    return config.robot.hip_width_m / 2 + config.robot.foot_width_m / 2


def plan_footsteps(
    request: WalkRequest,
    config: Config,
    origin: tuple[float, float] = (0.0, 0.0),
    heading0: float = 0.0,
    pad_s: float | None = None,
    stand: dict[str, tuple[FloatArray, float]] | None = None,
    first_lift_s: float | None = None,
    first: str | None = None,
) -> FootstepPlan:
    """Footholds, swings and the AZR timeline of a walk from a standstill, as ``request`` asks.

    The walk starts with the feet side by side about ``origin`` (world, m), the body heading
    ``heading0`` (rad), or from the soles ``stand`` (side -> world centre and yaw) where the robot
    stands otherwise (after a turn in place, or halted with one foot ahead). The first foot lifts
    after ``first_lift_s`` (s; by default ``gait.start_duration_s``): one double support when the
    walk takes over from another still moving (``WalkSession``), which may also choose the foot that
    swings ``first`` (by default ``leading_side``). ``pad_s`` extends the
    timeline past the end of the walk (standing still) so that the MPC's horizon and anticipative
    tail can look ahead; by default horizon + tail. The COM path heads along the travel: the body
    heading plus the walk angle (``walk_angle_rad``: pi walks backward, +-pi/2 sideways).
    """
    if request.path is not None:
        return _path_footsteps(request, config, origin, heading0, pad_s)
    request = fit_step_length(request, config)
    _check_request(request, config)
    phi = request.walk_angle_rad
    path = ReferencePath.constant(request.curvature, origin, heading0 + phi)
    first = first or leading_side(request)
    other = "left" if first == "right" else "right"
    if stand is None:
        half = config.robot.hip_width_m / 2
        placements = [(side, 0.0, phi, 0.0, -_SIDE_SIGN[side] * half) for side in (first, other)]
    else:
        placements = [_placement_of(side, *stand[side], path) for side in (first, other)]
    lift = request.start_s(config.gait) if first_lift_s is None else first_lift_s
    t_first_lift = _snap(lift, config.mpc.control_period_s)
    return _assemble(request, config, path, placements, [], t_first_lift, first, pad_s)


Placement = tuple[str, float, float, float, float]  # side, progress, phi, fwd_m, left_m (Foothold's)


def _placement_of(side: str, centre: FloatArray, yaw: float, path: ReferencePath) -> Placement:
    """A sole standing at world ``centre`` with ``yaw`` as a placement at the start of ``path``
    (progress 0): its heading offset and its place in that body frame, inverting ``irf_of``."""
    x, y = (float(v) for v in path.to_irf(np.asarray(centre, float)[:2], 0.0))
    phi = float(np.angle(np.exp(1j * (float(path.heading(0.0)) - yaw))))
    return side, 0.0, phi, x * math.sin(phi) + y * math.cos(phi), -x * math.cos(phi) + y * math.sin(phi)


def leading_side(request: WalkRequest) -> str:
    """The foot that swings first: the one on the side the walk goes to. Sideways, the foot on the
    side of travel (it steps out, the other closes); in place, the one on the side of the turn (it
    turns out, the other closes); otherwise the foot on the path's turning side, as in the paper
    (so a left turn mirrors a right one), which is the body's other foot when walking backward."""
    if request.in_place:
        return "left" if request.turn_in_place_rad > 0.0 else "right"
    if request.sideways:
        return "left" if math.sin(request.walk_angle_rad) > 0.0 else "right"
    if math.cos(request.walk_angle_rad) < 0.0:
        return "left" if request.direction == "right" else "right"
    return request.direction


def same_kind(a: WalkRequest, b: WalkRequest) -> bool:
    """Whether ``b`` can take over ``a``'s walk from its next step (``replan_footsteps``): the same
    walk angle (the COM path keeps its heading; only its curvature and the step change), or the
    same turn in place (its path is a point; only its end and its steps change). Anything else
    starts from a standstill."""
    if a.in_place or b.in_place:
        return a.turn_in_place_rad == b.turn_in_place_rad
    return abs(a.walk_angle_rad - b.walk_angle_rad) <= 1e-9


def _soles_apart_m(config: Config, a: tuple[FloatArray, float], b: tuple[FloatArray, float]) -> float:
    """A lower bound (m) of the distance between two soles at world centres and yaws ``a``, ``b``.

    Convex soles: their distance is reached at a vertex of one of them, and a vertex's distance to
    a convex polygon is at least its worst violation of that polygon's edges."""
    robot = config.robot
    pa = foot_rectangle(a[0], a[1], robot.foot_length_m, robot.foot_width_m)
    pb = foot_rectangle(b[0], b[1], robot.foot_length_m, robot.foot_width_m)
    (A, ca), (B, cb) = halfplanes(pa), halfplanes(pb)
    return min(float(np.min(np.max(pb @ A.T - ca, axis=1))), float(np.min(np.max(pa @ B.T - cb, axis=1))))


@functools.lru_cache(maxsize=256)  # a walk's every change asks again (3 ms a time)
def arc_half_width_m(config: Config, kappa: float, step_m: float, phi: float = 0.0) -> float:
    """Half the distance between the soles (m) on an arc of curvature ``kappa`` (1/m) at steps of
    ``step_m`` (m): the hip width's (Eq 20), or wider where that would bring them nearer than
    ``SOLE_CLEARANCE_M``.

    On concentric arcs the soles turn ``kappa D`` from one to the next; with steps shorter than a
    sole they stand beside each other so turned, and at 1 cm apart (0.15 m between centres, 0.14 m
    wide soles) their corners meet (the inner sole's toe or heel into the outer one). The stance
    widens until every pair of soles the walk puts side by side on the ground (the swing foot where
    it lifts and lands, beside the stance foot) keeps ``SOLE_CLEARANCE_M``. The paper's own walks
    (0.33 m steps, r >= 0.4 m: staggered by more than a sole) keep ``w_hip``."""
    path = ReferencePath.constant(kappa)
    # The soles the swing foot stands beside near the ground: where it lifts and lands, one step
    # behind and ahead of the stance foot (the first and last tenth of the swing, below ~1 cm of
    # the apex's 5, move it some 3 % of the step; in between it passes above).
    stance_progress = np.array([-1.0, -0.97, 0.97, 1.0]) * step_m

    def sole(progress: float, left: float) -> tuple[FloatArray, float]:
        x, y = irf_of(progress, phi, 0.0, left)
        return path.to_world(float(x), float(y)), float(path.heading(progress)) - phi

    def clear(half: float) -> bool:
        return all(
            _soles_apart_m(config, sole(0.0, sign * half), sole(float(p), -sign * half))
            >= SOLE_CLEARANCE_M - 1e-9
            for sign in (1.0, -1.0)  # the stance foot on the left, then on the right
            for p in stance_progress
        )

    return _widened_half_m(config, clear, f"on an arc of curvature {kappa:g} 1/m", 100)


@functools.lru_cache(maxsize=256)
def in_place_half_width_m(config: Config, turn_rad: float) -> float:
    """Half the distance between the soles (m) while turning in place by ``turn_rad`` per step.

    The foot on the turning side opens by twice that (it turns out ahead of the other, then the
    other closes to it), from the first step on, so that the body turns at its rate at once; at the
    robot's hip width its heel would swing into the other sole (0.15 m between centres, 0.14 m wide
    soles). The stance widens until the two soles keep ``SOLE_CLEARANCE_M`` through the whole
    opening: the first step's, from the standing stance, and every later one's (0.14 m off the body
    centre at 0.3 rad a step; one turn at the first step, the walk's first two steps at half its
    rate, needed 0.11: ``docs/design-notes.md``)."""
    standing = config.robot.hip_width_m / 2

    def clear(half: float) -> bool:
        return _opening_clear(config, turn_rad, standing, half) and _opening_clear(
            config, turn_rad, half, half
        )

    return _widened_half_m(config, clear, f"turning {turn_rad:.2f} rad per step", 200)


def _widened_half_m(config: Config, clear: Callable[[float], bool], what: str, tries: int) -> float:
    """The least half stance (m), from the hip width's up in ``tries`` 5 mm steps, that is ``clear``."""
    half = config.robot.hip_width_m / 2
    for _ in range(tries):
        if clear(half):
            return half
        half += 0.005
    raise InvalidRequestError(f"no stance keeps the soles apart {what}")


def _opening_clear(config: Config, turn_rad: float, stance_half: float, to_half: float) -> bool:
    """The turning-side sole opening by ``2 turn_rad`` about the body centre while moving from
    ``stance_half`` to ``to_half`` off it keeps ``SOLE_CLEARANCE_M`` to the other sole (at
    ``stance_half``)."""
    sign = 1.0 if turn_rad > 0 else -1.0  # the turning side: left (+y) for counter-clockwise
    stance = (np.array([0.0, -sign * stance_half]), 0.0)
    for lam in np.linspace(0.0, 1.0, 11):
        angle = lam * 2.0 * turn_rad
        radius = stance_half + lam * (to_half - stance_half)
        centre = np.array([-sign * radius * math.sin(angle), sign * radius * math.cos(angle)])
        if _soles_apart_m(config, stance, (centre, angle)) < SOLE_CLEARANCE_M - 1e-9:
            return False
    return True


def _path_footsteps(
    request: WalkRequest,
    config: Config,
    origin: tuple[float, float],
    heading0: float,
    pad_s: float | None,
) -> FootstepPlan:
    """Footsteps along ``request.path`` from the standstill at ``origin``, heading ``heading0``
    (``paths.py``): one step length for the whole path, shortened where its tightest turn needs it
    and so that a whole number of steps ends with the feet together at the path's end (unless
    ``request.steps`` stops the walk before); the first turn's foot first."""
    smooth = smooth_path(request.path, start=origin, heading=heading0)
    curvature = smooth.max_curvature
    radius = math.inf if curvature < 1e-6 else 1.0 / curvature
    walk = fit_step_length(dataclasses.replace(request, radius_m=radius), config)
    # The feet close at the path's end: n steps of at most the asked length cover it, and one more
    # brings the trailing foot beside the leading one. Fewer when ``request.steps`` caps the walk.
    strides = max(1, math.ceil(smooth.length_m / walk.step_length_m - 1e-9))
    if strides + 1 <= request.steps:
        walk = dataclasses.replace(walk, step_length_m=smooth.length_m / strides)
    steps = min(request.steps, strides + 1)
    first_turn = float(np.mean(smooth.reference.kappa(np.linspace(0.0, walk.step_length_m, 20))))
    side = "left" if first_turn > 0.0 else "right"
    walk = dataclasses.replace(walk, steps=steps, direction=side)
    try:
        _check_request(walk, config)  # at the path's tightest turn
    except InvalidRequestError as exc:
        raise InvalidRequestError(f"the path's tightest turn: {exc}") from None
    other = "left" if side == "right" else "right"
    t_first_lift = _snap(walk.start_s(config.gait), config.mpc.control_period_s)
    half = config.robot.hip_width_m / 2
    placements = [(s, 0.0, 0.0, 0.0, -_SIDE_SIGN[s] * half) for s in (side, other)]
    return _assemble(walk, config, smooth.reference, placements, [], t_first_lift, side, pad_s)


def replan_footsteps(
    plan: FootstepPlan,
    t_now: float,
    request: WalkRequest,
    first_lift_s: float | None = None,
    keep_until_s: float | None = None,
) -> FootstepPlan:
    """The same walk until the next step, then the steps of ``request`` (Fig. 3's piecewise radii).

    Everything that has started by ``t_now`` is kept: the footholds on the ground, the swing in
    progress and where it lands. From the next lift-off on, the new step length, duration and
    curvature apply: the reference path gets a new arc where the next step starts, so the IRF
    coordinates of the past (and of the current state) do not change. ``first_lift_s`` (s after
    ``t_now``) resumes a walk that was halted with its feet apart (``halt_footsteps``): the COM,
    at rest between them, has that long to shift onto the stance foot before the first lift-off.

    ``keep_until_s`` (s, at most ``t_now``: the present of the walk being changed) keeps ``plan``'s
    timeline before it as it is and recomputes only what follows, and only the footholds and boxes
    the change moves: a change then costs what the steps ahead cost, not what the walk's age does
    (``_assemble``). From there on the plan is the one a whole rebuild gives (``None``: rebuild).
    """
    config = plan.config
    if not same_kind(plan.request, request):
        raise InvalidRequestError(
            "a walk changes its speed, step and turn from its next step, not its walk angle or a turn "
            "in place: it comes to a stop first"
        )
    request = fit_step_length(request, config)
    _check_request(request, config)
    dt = config.mpc.control_period_s
    kept = [sw for sw in plan.swings if sw.t_start <= t_now + 1e-9]
    upcoming = [sw for sw in plan.swings if sw.t_start > t_now + 1e-9]
    count = 2 + len(kept)
    placements = [_placement(f) for f in plan.footholds[:count]]
    ds_new = request.step_duration_s * config.gait.double_support_ratio
    if first_lift_s is not None:
        t_next = _snap(t_now + first_lift_s, dt)
    elif upcoming and (not kept or kept[-1].to_index != len(plan.footholds) - 1):
        t_next = upcoming[0].t_start
    else:  # the closing step is under way (or the walk is over): step again after it
        t_next = max(_snap((kept[-1].t_end if kept else 0.0) + ds_new, dt), _snap(t_now + dt, dt))
    side = "left" if (kept[-1].side if kept else plan.swings[0].side) == "right" else "right"
    if not kept:
        side = leading_side(request)
    y_base = max(p[1] for p in placements)
    starts = [s for s in plan.path.starts if s < y_base - 1e-12]
    kappas = list(plan.path.kappas[: len(starts)])
    if request.curvature != (kappas[-1] if kappas else None):
        starts.append(y_base)
        kappas.append(request.curvature)
    if starts[0] != 0.0:  # the first segment always starts at 0
        starts.insert(0, 0.0)
        kappas.insert(0, plan.path.kappas[0])
    path = ReferencePath.build(starts, kappas, plan.path.origin, plan.path.heading0, extends=plan.path)
    base = None if keep_until_s is None else (plan, keep_until_s)
    return _assemble(request, config, path, placements, kept, t_next, side, None, base)


def halt_footsteps(
    plan: FootstepPlan, t_now: float, more_steps: int = 0, keep_until_s: float | None = None
) -> FootstepPlan:
    """The walk ended at a double support: the swing in progress (if any) and ``more_steps`` of the
    plan's next swings land where they were going, no further step is taken, and the feet stay where
    they are, apart, for the final double support (``end_duration_s``). Before the first lift-off
    (and ``more_steps`` 0) it ends at once, from the standstill. What has started by ``t_now`` is
    unchanged, so a planner continuing from the current one (``continue_from``) goes on smoothly.
    Whether the robot can stop there (its capture point over the last foot) is the MPC's to say:
    the session tries ``more_steps`` 0, then 1, ... ``keep_until_s``: as ``replan_footsteps``'s."""
    config = plan.config
    dt = config.mpc.control_period_s
    started = sum(1 for sw in plan.swings if sw.t_start <= t_now + 1e-9)
    kept = plan.swings[: min(started + more_steps, len(plan.swings))]
    count = 2 + len(kept)
    placements = [_placement(f) for f in plan.footholds[:count]]
    request = dataclasses.replace(plan.request, steps=0)  # no step added (not a request to validate)
    ds_t = request.step_duration_s * config.gait.double_support_ratio
    # With no step added the walk's end is its last landing (or now), plus end_duration_s.
    last_landing = max(kept[-1].t_end if kept else 0.0, t_now)
    # No step is added, so the side of a first new swing does not matter.
    side = plan.swings[0].side
    base = None if keep_until_s is None else (plan, keep_until_s)
    t_end = _snap(last_landing + ds_t, dt)
    return _assemble(request, config, plan.path, placements, kept, t_end, side, None, base)


def _placement(f: Foothold) -> Placement:
    return f.side, f.progress, f.phi, f.fwd_m, f.left_m


def _snap(t: float, dt: float) -> float:
    """Phase boundaries on the control grid, so every control cycle lies in one phase."""
    return round(t / dt) * dt


def _assemble(
    request: WalkRequest,
    config: Config,
    path: ReferencePath,
    placements: list[tuple[str, float]],
    kept: list[Swing],
    t_first_lift: float,
    first_side: str,
    pad_s: float | None,
    base: tuple[FootstepPlan, float] | None = None,
) -> FootstepPlan:
    """Add ``request.steps`` steps (the last one closing the feet) after the kept ones.

    ``base``: the plan this one changes and the time (s) before which its timeline is kept. The
    footholds it shares (the same placement, on the part of the path that did not change) keep their
    fitted AZR boxes, swing splines and poses; the timeline, the feet's trajectories and the legs'
    momentum are computed from a few samples before that time on (what the control cycle may still
    read) and copied before it. Every value from there on is the one a whole rebuild computes
    (``test_footsteps``), for a cost that does not grow with the walk's age."""
    mpc = config.mpc
    dt = mpc.control_period_s
    ds_t = request.step_duration_s * config.gait.double_support_ratio
    ss_t = request.step_duration_s - ds_t
    placements = list(placements)
    placements += _new_placements(request, config, placements, first_side)
    last_index: dict[str, int] = {}
    for i, (side, *_) in enumerate(placements[: len(placements) - request.steps]):
        last_index[side] = i
    swings = list(kept)
    starts = [0.0, 0.0] + [sw.t_end for sw in kept]
    ends = [math.inf] * len(starts)
    for sw in kept:
        ends[sw.from_index] = sw.t_start
    t = t_first_lift
    group = kept[-1].group + 1 if kept else 0
    for k in range(len(placements) - request.steps, len(placements)):
        side = placements[k][0]
        t_lift, t_land = t, _snap(t + ss_t, dt)
        ends[last_index[side]] = t_lift
        swings.append(Swing(side, t_lift, t_land, last_index[side], k, group))
        starts.append(t_land)
        ends.append(math.inf)
        last_index[side] = k
        t = _snap(t_land + ds_t, dt)
    duration = _snap(t - ds_t + config.gait.end_duration_s, dt)
    ends = [min(e, duration) for e in ends]
    previous = base[0] if base is not None else None
    same_until = -math.inf if previous is None else _same_path_until(previous.path, path)
    reach = 0.5 * math.hypot(config.robot.foot_length_m, config.robot.foot_width_m)
    reused: set[int] = set()  # footholds (and their AZR boxes) as ``previous`` has them
    footholds = []
    for i, (placement, t_start, t_end) in enumerate(zip(placements, starts, ends, strict=True)):
        old = previous.footholds[i] if previous is not None and i < len(previous.footholds) else None
        if (
            old is not None
            and _placement(old) == placement
            and max(old.progress, old.y_irf + reach) < same_until - 1e-9
        ):
            same_time = old.t_start == t_start and old.t_end == t_end
            footholds.append(old if same_time else dataclasses.replace(old, t_start=t_start, t_end=t_end))
            reused.add(i)
            continue
        side, progress, phi, fwd, left = placement
        x_irf, y_irf = (float(v) for v in irf_of(progress, phi, fwd, left))
        xy = path.to_world(x_irf, y_irf)
        yaw = float(path.heading(progress)) - phi
        footholds.append(
            Foothold(
                side, x_irf, y_irf, float(xy[0]), float(xy[1]), yaw, t_start, t_end, progress, phi, fwd, left
            )
        )
    pad = pad_s if pad_s is not None else mpc.horizon_s + mpc.tail_duration_s + mpc.horizon_sample_s
    n = round((duration + pad) / dt) + 1
    plan = FootstepPlan(
        config=config,
        request=request,
        path=path,
        footholds=footholds,
        swings=swings,
        duration_s=duration,
        dt=dt,
        support=np.zeros(n, np.int8),
        zmp_lo=np.zeros((n, 2)),
        zmp_hi=np.zeros((n, 2)),
        zmp_ref=np.zeros((n, 2)),
        vel_ref=np.zeros((n, 2)),
        kappa_ref=np.zeros(n),
    )
    if previous is None:
        _fill_timeline(plan)
        return plan
    # What the control cycle reads starts at its present (``continue_from`` takes the walk at a
    # later cycle); a few samples before it, for the reads one interval back (``momentum_over``).
    # The legs' momentum there smooths the timeline and the feet over ``smoothing_reach_samples``
    # before it: those are made from there (the past of a walk changed before its first step is in
    # another IRF than the plan it changes).
    first = min(max(round(base[1] / dt) - KEEP_MARGIN_SAMPLES, 0), previous.support.size, n)
    first_timeline = max(first - smoothing_reach_samples(config), 0)
    plan._rows_from = min(previous._rows_from, first_timeline)
    _fill_timeline(plan, previous, reused, first_timeline)
    kept_keys = {(sw.from_index, sw.to_index) for sw in kept}
    plan._splines.update({key: spline for key, spline in previous._splines.items() if key in kept_keys})
    before = previous._trajectories()
    plan._feet = {
        side: plan._foot_trajectory(side, first_timeline, before[side]) for side in ("left", "right")
    }
    if previous._leg_momentum is not None:
        plan._momentum_before = (previous._leg_momentum, first)
    return plan


# Samples before a change's present that it recomputes too (``_assemble``): the cycle reads one
# horizon interval (10 periods) back at most.
KEEP_MARGIN_SAMPLES = 16


def rows_read_from(config: Config, k: int) -> int:
    """The first timeline sample that planning from sample ``k`` on reads (a change, a halt:
    ``_assemble``; the control cycle reads less far back)."""
    return max(k - KEEP_MARGIN_SAMPLES - smoothing_reach_samples(config), 0)


def smoothing_reach_samples(config: Config) -> int:
    """How many samples before a sample the legs' momentum there reads (``momentum.py``): the reference
    COM smooths the ZMP reference over ``1 / omega`` (gaussian_filter1d's default reach, 4 sigma),
    and two differences follow (with a margin)."""
    sigma = 1.0 / (config.robot.omega * config.mpc.control_period_s)
    return int(4.0 * sigma + 0.5) + 4


def _same_path_until(old: ReferencePath, new: ReferencePath) -> float:
    """The arc length (m) up to which the two paths are the same (inf: the same path)."""
    if not (np.array_equal(old.origin, new.origin) and old.heading0 == new.heading0):
        return -math.inf
    count = min(old.starts.size, new.starts.size)
    for i in range(count):
        if old.starts[i] != new.starts[i] or old.kappas[i] != new.kappas[i]:
            return float(min(old.starts[i], new.starts[i])) if i > 0 else -math.inf
    if old.starts.size == new.starts.size:
        return math.inf
    return float((old if old.starts.size > count else new).starts[count])


def _new_placements(
    request: WalkRequest, config: Config, placements: list[Placement], first: str
) -> list[Placement]:
    """The ``request.steps`` placements after ``placements``, the last one closing the feet.

    Forward, backward and on arcs the feet pass each other: foot ``k`` lands at arc length ``k D``
    beyond the last (Eq 19 in the IRF). Sideways the foot on the side of travel steps out a step
    ahead of the body's lateral progress and the other closes to the hip width beside it, so the
    soles never come nearer than standing; forward and sideways mix (the along-path part passes,
    the sideways part steps out). In place the path is a point: the foot on the turning side turns
    out ``2 psi`` ahead of the other (``psi`` at the first step) and the other closes to it, at the
    widened stance of ``in_place_half_width_m``."""
    steps = request.steps
    other = "left" if first == "right" else "right"
    y_base = max(p[1] for p in placements)
    phi = request.walk_angle_rad
    half = config.robot.hip_width_m / 2
    if request.in_place:
        half = in_place_half_width_m(config, request.turn_in_place_rad)
    elif request.curvature != 0.0:
        half = arc_half_width_m(config, request.curvature, request.step_length_m, phi)
    lateral_side = "left" if math.sin(phi) > 0.0 else "right"
    if request.in_place:
        turns = _in_place_turns(request, placements, first)
    new = []
    for k in range(1, steps + 1):
        side = first if k % 2 == 1 else other
        n = min(k, steps - 1) if steps > 1 else 0
        left = -_SIDE_SIGN[side] * half
        if request.in_place:
            new.append((side, y_base, turns[k - 1], 0.0, left))
            continue
        if request.sideways and side == lateral_side and steps > 1:
            left += (min(k + 1, steps - 1) - n) * request.step_length_m * math.sin(phi)
        new.append((side, y_base + n * request.step_length_m, phi, 0.0, left))
    return new


def _in_place_turns(request: WalkRequest, placements: list[Placement], first: str) -> list[float]:
    """The heading offsets ``phi`` (rad) of a turn in place's new steps after ``placements``.

    The foot on the turning side opens two turns beyond the other (at a walk's first step too,
    from the feet side by side), the other closes to it, and the last step closes the feet. A turn
    given its end (``in_place_end_rad``) takes its last two steps there: the first opens toward it
    by at most two turns (the stance is widened for no more), the last closes."""
    psi = request.turn_in_place_rad
    turning = "left" if psi > 0.0 else "right"
    phis = {side: phi for side, _, phi, _, _ in placements}
    end = request.in_place_end_rad
    out = []
    side = first
    for k in range(1, request.steps + 1):
        other = "left" if side == "right" else "right"
        if k == request.steps:
            phi = phis[other]  # the feet close
        elif end is not None and k == request.steps - 1:
            phi = phis[other] + min(max(-end - phis[other], -2 * abs(psi)), 2 * abs(psi))
        elif side == turning:
            phi = phis[other] - 2 * psi
        else:
            phi = phis[other]
        phis[side] = phi
        out.append(phi)
        side = other
    return out


def _fill_timeline(
    plan: FootstepPlan,
    previous: FootstepPlan | None = None,
    reused: set[int] | frozenset[int] = frozenset(),
    first: int = 0,
) -> None:
    """Per control cycle: support, the AZR box in the IRF (fitted to the world polygon), references.

    From sample ``first`` on (before it: ``previous``'s timeline), the boxes of the footholds in
    ``reused`` taken from ``previous`` (``_assemble``)."""
    config, path = plan.config, plan.path
    robot, margin = config.robot, config.mpc.zmp_margin_m
    # Nominal boxes start inside the soles by the margin (exact for a straight walk); the fit then
    # removes what the IRF's bend adds. IRF x is lateral (sole width), y forward (sole length).
    half = np.array([robot.foot_width_m / 2, robot.foot_length_m / 2]) - margin
    forward_extra = config.mpc.zmp_margin_forward_m - margin
    rect = {}

    Box = tuple[FloatArray, FloatArray]

    def cached(key: tuple, make: Callable[[], Box]) -> Box:
        """The box ``key`` (kind, footholds...): ``previous``'s when its footholds are ``reused``."""
        box = plan._boxes.get(key)
        if box is None:
            box = previous._boxes.get(key) if previous is not None and set(key[1:]) <= reused else None
            plan._boxes[key] = box = box if box is not None else make()
        return box

    def corners(i: int) -> FloatArray:
        if i not in rect:
            f = plan.footholds[i]
            rect[i] = foot_rectangle((f.x, f.y), f.yaw, robot.foot_length_m, robot.foot_width_m)
        return rect[i]

    def turned(i: int) -> float:
        """The sole's yaw from the IRF's axes at its centre (rad): 0 on the paper's walks, +-pi/2
        sideways, anything in place."""
        f = plan.footholds[i]
        return f.yaw - float(path.heading(f.y_irf))

    def across(i: int) -> bool:
        """The sole's length lies nearer the IRF's x than its y (sideways, in place)."""
        return abs(math.sin(turned(i))) > abs(math.cos(turned(i)))

    def aligned(i: int) -> bool:
        """The sole lies along the IRF's axes (along or across the path)."""
        return min(abs(math.cos(turned(i))), abs(math.sin(turned(i)))) < 1e-9

    def half_of(i: int) -> FloatArray:
        """Half sizes of the nominal box: the sole's less the margin, along the IRF's axes; for a
        sole turned from them, the largest box inside it (then fitted like any other)."""
        if aligned(i):
            return half[::-1] if across(i) else half
        c, s = abs(math.cos(turned(i))), abs(math.sin(turned(i)))
        return _inscribed_half(robot.foot_length_m / 2, robot.foot_width_m / 2, c, s) - margin

    def foot_box(i: int) -> tuple[FloatArray, FloatArray]:
        return cached(("foot", i), lambda: fit_foot_box(i))

    def fit_foot_box(i: int) -> tuple[FloatArray, FloatArray]:
        f = plan.footholds[i]
        c = np.array([f.x_irf, f.y_irf])
        lo, hi = fit_irf_box(path, c - half_of(i), c + half_of(i), halfplanes(corners(i)), margin)
        # Toe and heel keep a larger margin than the sides (on a sole along the axes: a turned
        # one's box touches only its sides).
        if not aligned(i):
            return lo, hi
        extra = np.array([forward_extra, 0.0]) if across(i) else np.array([0.0, forward_extra])
        return lo + extra, hi - extra

    def pair_box(i: int, j: int) -> tuple[FloatArray, FloatArray]:
        """Box spanning two side-by-side footholds (start and end of the walk), fitted to their hull."""

        def fit() -> tuple[FloatArray, FloatArray]:
            a, b = plan.footholds[i], plan.footholds[j]
            ca, cb = np.array([a.x_irf, a.y_irf]), np.array([b.x_irf, b.y_irf])
            lo = np.minimum(ca - half_of(i), cb - half_of(j))
            hi = np.maximum(ca + half_of(i), cb + half_of(j))
            hull = halfplanes(convex_polygon(np.concatenate([corners(i), corners(j)])))
            return fit_irf_box(path, lo, hi, hull, margin)

        return cached(("pair", i, j), fit)

    def middle_box(i: int, j: int) -> tuple[FloatArray, FloatArray]:
        """A foot-sized box about the midpoint of two footholds one ahead of the other (a halted
        walk), fitted to their hull: a box spanning both would be a sliver of the diagonal hull."""

        def fit() -> tuple[FloatArray, FloatArray]:
            a, b = plan.footholds[i], plan.footholds[j]
            centre = 0.5 * np.array([a.x_irf + b.x_irf, a.y_irf + b.y_irf])
            hull = halfplanes(convex_polygon(np.concatenate([corners(i), corners(j)])))
            return fit_irf_box(path, centre - half_of(i), centre + half_of(i), hull, margin)

        return cached(("middle", i, j), fit)

    # Every new foothold's box is fitted (a walk whose box the margin does not fit is refused up
    # front), once: a change keeps those of the footholds it keeps, and fits the rest when a key
    # frame its timeline reaches needs them.
    for i in range(len(plan.footholds)):
        if i not in reused:
            foot_box(i)
    makers = {"foot": foot_box, "pair": pair_box, "middle": middle_box}

    def box_of(key: tuple) -> Box:
        return makers[key[0]](*key[1:])

    # Key frames (time, box, support): the box moves linearly between them (Minkowski interpolation,
    # which stays inside the hull of the two feet), then each interpolated box is checked again. A
    # key frame names its box (``box_of``), fitted when the timeline reaches it.
    ds_t = plan.request.step_duration_s * config.gait.double_support_ratio
    # The standstill's box: over both soles side by side, or about their middle when the robot stands
    # with one ahead of the other (a walk after a halt that starts afresh).
    start_box = ("pair", 0, 1) if plan.footholds[0].beside(plan.footholds[1]) else ("middle", 0, 1)
    if not plan.swings:  # halted before the first lift-off: the standstill's double support
        _fill_boxes(plan, [(0.0, start_box, (0, 1))], box_of, margin, first, previous)
        return
    first_stance = plan.swings[0].from_index ^ 1  # the foothold that is not lifted first (0 <-> 1)
    keys: list[tuple[float, tuple, tuple[int, ...]]] = [
        (0.0, start_box, (0, 1)),
        (plan.swings[0].t_start - ds_t, start_box, (0, 1)),
    ]

    def halt_keys(landed: int, t_landed: float) -> list:
        """Halted with the feet apart: the ZMP goes onto the foot just landed, as in any step, to
        stop the COM's walking speed (its capture point is over that foot), then back to the
        middle for the standstill."""
        partner = max(i for i in range(landed) if plan.footholds[i].side != plan.footholds[landed].side)
        feet = (landed, partner)
        middle = (t_landed + config.gait.end_duration_s / 2, ("middle", landed, partner), feet)
        return [(t_landed, ("foot", landed), feet), middle]

    stance = first_stance
    previous_end = None
    for swing in plan.swings:
        # (the double support itself is ds_t snapped to the control grid: up to one period longer)
        if previous_end is not None and swing.t_start > previous_end + ds_t + plan.dt + 1e-9:
            # A pause (halted, then resumed): the halt's boxes, held until one double support
            # before the lift-off, as a walk from a standstill does.
            pause = halt_keys(stance, previous_end + ds_t)
            keys += [*pause, (swing.t_start - ds_t, pause[-1][1], pause[-1][2])]
        keys.append((swing.t_start, ("foot", stance), (stance,)))
        keys.append((swing.t_end, ("foot", stance), (stance,)))
        stance, previous_end = swing.to_index, swing.t_end
    last = plan.swings[-1].to_index
    partner = max(
        i for i in range(len(plan.footholds)) if plan.footholds[i].side != plan.footholds[last].side
    )
    t_landed = plan.swings[-1].t_end + ds_t
    if not plan.footholds[last].beside(plan.footholds[partner]):
        keys += halt_keys(last, t_landed)
    else:
        keys.append((t_landed, ("pair", last, partner), (last, partner)))
    _fill_boxes(plan, keys, box_of, margin, first, previous)
    # Reference forward speed: per command (group of swings, in order), its advance over its
    # duration; the later command's where two meet.
    t_grid = np.arange(first, plan.support.size) * plan.dt
    groups: dict[int, list[Swing]] = {}
    for sw in plan.swings:
        groups.setdefault(sw.group, []).append(sw)
    ordered = [groups[g] for g in sorted(groups)]
    reached = np.maximum.accumulate(np.fromiter((f.progress for f in plan.footholds), float))
    window = plan.vel_ref[first:]
    for g, members in enumerate(ordered):
        later = ordered[g + 1][0] if g + 1 < len(ordered) else None
        t0 = members[0].t_start
        # Until the next command's first lift-off, or the end of this one's double support when
        # the walk stood still in between (halted, then resumed).
        t1 = min(later.t_start, members[-1].t_end + ds_t) if later else members[-1].t_end
        if t_grid.size == 0 or t1 + 1e-9 < t_grid[0]:
            continue
        y0 = reached[members[0].to_index - 1]
        y1 = plan.footholds[members[-1].to_index].progress
        span = (t_grid >= t0 - 1e-9) & (t_grid <= t1 + 1e-9)
        window[span, 1] = (y1 - y0) / (t1 - t0)
    if previous is not None:
        plan.vel_ref[:first] = previous.vel_ref[:first]


def _inscribed_half(length_half: float, width_half: float, c: float, s: float) -> FloatArray:
    """Half sizes ``(hx, hy)`` (IRF x, y) of the largest box of the sole's own proportions centred
    in a sole of half length and width ``(length_half, width_half)`` turned by an angle of
    ``|cos| = c`` and ``|sin| = s`` from the IRF's y. Its corners satisfy ``hx s + hy c <=
    length_half`` and ``hx c + hy s <= width_half``; keeping the proportions keeps the lateral room
    the lateral MPC needs (the largest-area box is a sliver along the sole)."""
    along = length_half / (width_half * s + length_half * c)
    across = width_half / (width_half * c + length_half * s)
    scale = min(along, across)
    return np.array([scale * width_half, scale * length_half])


def _path_key(path: ReferencePath, lo: FloatArray, hi: FloatArray) -> tuple:
    """What the fit of the boxes ``[lo, hi]`` reads of ``path``: the segments over their arc
    lengths, and where those start in the world."""
    first, last = (int(i) for i in path.segment(np.array([lo[:, 1].min(), hi[:, 1].max()])))
    rows = slice(first, last + 1)
    return (
        path.starts[rows].tobytes(),
        path.kappas[rows].tobytes(),
        path.seg_origin[rows].tobytes(),
        path.seg_heading[rows].tobytes(),
    )


def _contacts_per_sample(plan: FootstepPlan, t_grid: FloatArray) -> list[list[Foothold]]:
    """``plan.on_ground(t)`` at every time of ``t_grid`` (sorted), in one pass over the footholds:
    each foothold is entered in the samples of its contact, in the footholds' order, so the lists
    are the same as ``on_ground``'s. Linear in the walk's length (``on_ground`` per sample is
    quadratic: 28 s for a 1,000-step walk)."""
    eps = 1e-9
    contacts: list[list[Foothold]] = [[] for _ in range(t_grid.size)]
    if t_grid.size == 0:
        return contacts
    t_first = float(t_grid[0])
    for f in plan.footholds:
        if f.t_end + eps < t_first:
            continue  # off the ground before the grid starts
        first = int(np.searchsorted(t_grid, f.t_start - eps, side="left"))
        last = int(np.searchsorted(t_grid, f.t_end + eps, side="right"))
        for i in range(first, last):
            contacts[i].append(f)
    return contacts


def _fill_boxes(
    plan: FootstepPlan,
    keys: list[tuple[float, tuple, tuple[int, ...]]],
    box_of: Callable[[tuple], tuple[FloatArray, FloatArray]],
    margin: float,
    first: int = 0,
    previous: FootstepPlan | None = None,
) -> None:
    """Support, AZR box and reference ZMP per control cycle from the key frames (time, the box's
    name for ``box_of``, feet):
    between two key frames the box moves linearly, and past the last it stays. Over the whole grid
    at once (a loop per sample took 0.5 s of a 104-step walk's 1.2 s of planning, the robot standing
    meanwhile); the same values as sample by sample. From sample ``first`` on; before it,
    ``previous``'s (a walk changed from there on: ``_assemble``)."""
    path, dt = plan.path, plan.dt
    plan.box_keys = [(float(k[0]), tuple(k[2])) for k in keys]
    if previous is not None:
        for name in ("support", "zmp_lo", "zmp_hi", "zmp_ref", "kappa_ref"):
            getattr(plan, name)[:first] = getattr(previous, name)[:first]
    support, zmp_lo, zmp_hi = plan.support[first:], plan.zmp_lo[first:], plan.zmp_hi[first:]
    n = support.size
    t_grid = np.arange(first, first + n) * dt
    if n == 0:
        return
    # The key frames from the last one at or before the grid's start (the earlier ones no sample
    # of the grid lies between).
    start = max(bisect.bisect_right([k[0] for k in keys], float(t_grid[0]) + 1e-9) - 1, 0)
    keys = keys[start:]
    key_t = np.array([k[0] for k in keys])
    boxes = [box_of(k[1]) for k in keys]
    key_lo = np.array([box[0] for box in boxes], float).reshape(len(keys), -1)
    key_hi = np.array([box[1] for box in boxes], float).reshape(len(keys), -1)
    contacts = _contacts_per_sample(plan, t_grid)
    j = np.searchsorted(key_t, t_grid + 1e-9, side="right") - 1
    past = j >= len(keys) - 1
    j0 = np.where(past, len(keys) - 1, j)
    j1 = np.where(past, len(keys) - 1, j + 1) % len(keys)
    t0, t1 = key_t[j0], key_t[j1]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(t1 <= t0, 0.0, np.minimum(np.maximum((t_grid - t0) / (t1 - t0), 0.0), 1.0))
    lam = lam[:, None]
    zmp_lo[:] = (1 - lam) * key_lo[j0] + lam * key_lo[j1]
    zmp_hi[:] = (1 - lam) * key_hi[j0] + lam * key_hi[j1]
    zmp_lo[past], zmp_hi[past] = key_lo[-1], key_hi[-1]
    moving = ~past & (np.any(key_lo[j0] != key_lo[j1], axis=1) | np.any(key_hi[j0] != key_hi[j1], axis=1))
    walking = t_grid <= plan.duration_s
    count = np.fromiter((len(c) for c in contacts), int, n)
    left = np.fromiter((len(c) == 1 and c[0].side == "left" for c in contacts), bool, n)
    single = walking & (count == 1)
    support[:] = SUPPORT_DOUBLE
    support[single & left] = SUPPORT_LEFT
    support[single & ~left] = SUPPORT_RIGHT
    # Moving boxes in double support are fitted again, in one batch per support polygon.
    refit: dict[tuple, list[int]] = {}
    for i in np.flatnonzero(moving & walking & (count > 1)):
        refit.setdefault(tuple((f.x, f.y, f.yaw) for f in contacts[i]), []).append(int(i))
    known = previous._refits if previous is not None else {}
    for feet, samples in refit.items():
        key = (
            feet,
            zmp_lo[samples].tobytes(),
            zmp_hi[samples].tobytes(),
            _path_key(path, zmp_lo[samples], zmp_hi[samples]),
        )
        fitted = known.get(key)
        if fitted is None:
            polygon = halfplanes(plan._polygon_of(contacts[samples[0]]))
            fitted = fit_irf_boxes(path, zmp_lo[samples], zmp_hi[samples], polygon, margin)
        plan._refits[key] = fitted
        zmp_lo[samples], zmp_hi[samples] = fitted
    plan.zmp_ref[first:] = 0.5 * (zmp_lo + zmp_hi)
    plan.kappa_ref[first:] = path.kappa(plan.zmp_ref[first:, 1])

"""Footholds moved from the plan while the robot walks (step adjustment), without a replan.

A walk's footsteps are planned once (``footsteps.py``): footholds, swings and, per control cycle,
the AZR box the MPC keeps the ZMP in. Step adjustment (``control/step_adjuster.py``) moves the
foothold of the swing in progress by an offset in the IRF each cycle; a full replan of the walk
costs 80-140 ms, which a control cycle cannot spend. Here the offset is laid on the plan instead:

* the AZR: the timeline's box is a piecewise-linear blend of footholds' boxes between key frames
  (``_fill_timeline``: a stance sole's box in single support, moving from one sole's to the next
  in double support, over both at the walk's ends). Each foothold's **share** of the box follows
  the same key frames: 1 where the box is its own, 1/2 where it spans it and another, 0 where it is
  another's, linear in between. Moving foothold ``i`` by ``d`` (IRF, m) moves every sample's box
  and reference ZMP by ``share_i d``, and the anticipative tail (Eq 14) by the tail's integral of
  it. In the IRF a turn is straight, so the moved box lies on the moved sole as the planned one
  lies on the planned sole (to the first order in ``d`` of the box fit's bend);
* the feet: the swing into ``i`` goes to the moved foothold, the foot stands there, and its next
  swing blends the offset out (a smoothstep of its phase). A foothold moved before its swing is
  blended in by the same smoothstep; one moved during it is **retargeted**: from the foot's offset
  and its rate at that moment, a cubic to the new offset at rest at touch-down (a smoothstep is
  that cubic from rest at lift-off), so the swing foot's reference keeps its position and velocity
  through every change. Scaling the smoothstep by the new offset instead jumped the foot by the
  change times the smoothstep (most of it late in the swing: 1.4 cm in one 4 ms cycle), which the
  leg passed on to the stance foot and to the estimate the next choice was made from.
  The moved foothold is the IRF point ``(x_i + d_x, y_i + d_y)`` in the world, its yaw the path's
  heading there (on an arc a foothold moved along the path turns with it, as the IRF says).

The footholds after the moved one are the commanded walk's; the MPC, planning on the moved boxes,
brings the COM back to them. Pure numpy, no ROS.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.planning.footsteps import FootstepPlan, Swing
from irf_gait_ros.planning.mpc import tail_weights

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MovedFoothold:
    """Foothold ``index`` moved by ``offset_irf`` (IRF x right, y along the path, m): its world
    offset (m) and yaw change (rad) where it stands. ``retarget_t`` (s): when the swing into it
    was last retargeted, with the foot's offset then (``retarget_from``: world dx, dy in m, yaw in
    rad) and its rate (``retarget_rate``, per s); -inf: moved before its swing (from rest at
    lift-off)."""

    index: int
    offset_irf: FloatArray
    offset_world: FloatArray
    yaw_change_rad: float
    retarget_t: float = -math.inf
    retarget_from: FloatArray = field(default_factory=lambda: np.zeros(3))
    retarget_rate: FloatArray = field(default_factory=lambda: np.zeros(3))

    @property
    def target(self) -> FloatArray:
        """Where the foot's offset ends (world dx, dy m, yaw rad)."""
        return np.array([self.offset_world[0], self.offset_world[1], self.yaw_change_rad])


def _smoothstep(s: FloatArray | float) -> FloatArray | float:
    """0 -> 1 with zero slope at both ends (the swing's lift-off and touch-down)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _cubic_to_rest(
    t0: float, t1: float, start: FloatArray, rate: FloatArray, end: FloatArray, t: float
) -> tuple[FloatArray, FloatArray]:
    """The cubic Hermite from ``start`` at ``rate`` (per s) at ``t0`` to ``end`` at rest at ``t1``
    (s), and its rate, at ``t`` (clamped to ``[t0, t1]``): scipy's ``CubicHermiteSpline`` written
    out for its one segment, which runs every control cycle."""
    span = t1 - t0
    if span <= 0.0:
        return end.copy(), np.zeros_like(end)
    s = min(max((t - t0) / span, 0.0), 1.0)
    h00, h10, h01 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, 3 * s**2 - 2 * s**3
    d00, d10, d01 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, 6 * s - 6 * s**2
    value = h00 * start + h10 * span * rate + h01 * end
    return value, (d00 * start + d10 * span * rate + d01 * end) / span


class FootholdShifts:
    """The footholds of one walk moved from its plan, and what that does to its AZR and its feet.

    ``tail_weights`` (per control period past the horizon, from ``tail_start`` periods on) are the
    MPC's anticipative tail (``mpc.tail_weights``), so the tail of a moved box is integrated as the
    planned one's is."""

    def __init__(self, plan: FootstepPlan, tail_weights: FloatArray, tail_start: int) -> None:
        self.plan = plan
        self.tail_weights = np.asarray(tail_weights, float)
        self.tail_start = int(tail_start)
        self.moved: dict[int, MovedFoothold] = {}
        self._shares: dict[int, FloatArray] = {}  # foothold -> its share at each key frame

    # Made at the first move (every planner of a walk has its shifts; few walks move a foothold):
    # they are as long as the walk is old.
    @functools.cached_property
    def _key_t(self) -> FloatArray:
        return np.array([t for t, _ in self.plan.box_keys])

    @functools.cached_property
    def _key_feet(self) -> list[tuple[int, ...]]:
        return [feet for _, feet in self.plan.box_keys]

    @functools.cached_property
    def _swing_in(self) -> dict[int, Swing]:
        return {sw.to_index: sw for sw in self.plan.swings}

    @functools.cached_property
    def _swing_out(self) -> dict[int, Swing]:
        return {sw.from_index: sw for sw in self.plan.swings}

    def __bool__(self) -> bool:
        return bool(self.moved)

    # ----- the offsets --------------------------------------------------------------------------
    def move(self, index: int, offset_irf: FloatArray, t: float | None = None) -> MovedFoothold:
        """Move foothold ``index`` by ``offset_irf`` from where the plan put it (IRF, m); at ``t``
        (s) within the swing into it, that swing is retargeted from where its foot is then."""
        plan, path = self.plan, self.plan.path
        f = plan.footholds[index]
        d = np.asarray(offset_irf, float).reshape(2)
        old = self.moved.get(index)
        if old is not None and np.array_equal(old.offset_irf, d):
            return old
        planned = path.to_world(f.x_irf, f.y_irf)
        moved = path.to_world(f.x_irf + d[0], f.y_irf + d[1])
        turn = float(path.heading(f.y_irf + d[1]) - path.heading(f.y_irf))
        entry = MovedFoothold(index, d, np.asarray(moved - planned, float).reshape(2), turn)
        swing = self._swing_in.get(index)
        carried = False  # the foot carries some of the old offset (or is on its way to it)
        if t is not None and swing is not None and swing.t_start < t < swing.t_end:
            start, rate = self.foot_offset(index, t) if old is not None else (np.zeros(3), np.zeros(3))
            entry = replace(entry, retarget_t=t, retarget_from=start, retarget_rate=rate)
            carried = bool(np.any(start) or np.any(rate))
        if not np.any(d) and not carried:
            self.moved.pop(index, None)
        else:
            self.moved[index] = entry
        return entry

    def carry(self, moved: MovedFoothold) -> MovedFoothold:
        """Take over a foothold moved on another plan of the same footholds (a change of walk): the
        foot goes where it went, in the world; its IRF offset is this plan's (a change's path may
        bend differently where the moved foothold lies)."""
        f = self.plan.footholds[moved.index]
        target = self.plan.path.to_world(f.x_irf, f.y_irf) + moved.offset_world
        irf = self.plan.path.to_irf(target, f.y_irf)
        entry = replace(moved, offset_irf=np.asarray(irf, float) - (f.x_irf, f.y_irf))  # its swing's too
        self.moved[moved.index] = entry
        return entry

    def offset(self, index: int) -> FloatArray:
        """The IRF offset of foothold ``index`` (zero when it is where the plan put it)."""
        entry = self.moved.get(index)
        return entry.offset_irf.copy() if entry is not None else np.zeros(2)

    def forget_before(self, t: float) -> None:
        """Drop the footholds that no longer shape the plan by ``t`` (s): the foot has left them
        and the AZR has no share of them from then on."""
        for index in list(self.moved):
            swing_out = self._swing_out.get(index)
            if swing_out is not None and t > swing_out.t_end + 1e-9 and self._last_share_time(index) < t:
                del self.moved[index]

    def _last_share_time(self, index: int) -> float:
        """When foothold ``index``'s share of the AZR is 0 for good (s; inf: it keeps one)."""
        nonzero = np.flatnonzero(self._shares_at_keys(index))
        if nonzero.size == 0:
            return -math.inf
        if nonzero[-1] + 1 >= self._key_t.size:
            return math.inf
        return float(self._key_t[nonzero[-1] + 1])

    # ----- the AZR ------------------------------------------------------------------------------
    def _shares_at_keys(self, index: int) -> FloatArray:
        if index not in self._shares:
            self._shares[index] = np.array(
                [(1.0 / len(feet)) if index in feet else 0.0 for feet in self._key_feet]
            )
        return self._shares[index]

    def share(self, index: int, samples: NDArray[np.intp]) -> FloatArray:
        """Foothold ``index``'s share of the AZR box at timeline ``samples``: the key frames' shares,
        interpolated as ``footsteps._fill_boxes`` interpolates their boxes."""
        return self._interpolated(self._shares_at_keys(index), samples)

    def _interpolated(self, shares: FloatArray, samples: NDArray[np.intp]) -> FloatArray:
        key_t = self._key_t
        t = np.asarray(samples, float) * self.plan.dt
        j = np.searchsorted(key_t, t + 1e-9, side="right") - 1
        last = key_t.size - 1
        past = j >= last
        j0 = np.clip(j, 0, last)
        j1 = np.where(past, last, j0 + 1)
        t0, t1 = key_t[j0], key_t[j1]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(t1 <= t0, 0.0, np.clip((t - t0) / (t1 - t0), 0.0, 1.0))
        value = (1.0 - lam) * shares[j0] + lam * shares[j1]
        return np.where(j < 0, shares[0], value)

    def box_offsets(self, idx: NDArray[np.intp], k: int, frame: str = "irf") -> tuple[FloatArray, FloatArray]:
        """What the moved footholds add to the AZR box and reference ZMP at the horizon samples
        ``idx`` ((N, 2), m) and to the anticipative tail from cycle ``k`` ((2,), m), in the IRF or
        the world (``frame``)."""
        move = np.zeros((len(idx), 2))
        tail = np.zeros(2)
        if not self.moved:
            return move, tail
        w = self.tail_weights
        first = k + self.tail_start
        tail_samples = np.minimum(np.arange(first, first + w.size), self.plan.support.size - 1)
        for index, entry in self.moved.items():
            d = entry.offset_irf if frame == "irf" else entry.offset_world
            move += self.share(index, idx)[:, None] * d
            tail += float(w @ self.share(index, tail_samples)) * d
        return move, tail

    def anticipation(self, index: int, k: int, omega: float) -> float:
        """Eq 14's weight of foothold ``index`` from timeline sample ``k`` on: ``omega int_0^inf
        exp(-omega tau) s(t_k + tau) dtau``, ``s`` its share of the AZR (``omega`` in 1/s, the
        integral over the horizon and the anticipative tail, per control period, the last share
        held on: ``mpc.tail_weights`` from now). Moving it by
        ``d`` (m) moves the DCM of a plan that keeps its ZMP where it is in the boxes by this times
        ``d``: the stability constraint's right-hand side moves so."""
        shares = self._shares_at_keys(index)
        if not np.any(shares):
            return 0.0
        n = self.tail_start + self.tail_weights.size
        samples = np.minimum(np.arange(k, k + n), self.plan.support.size - 1)
        return float(tail_weights(omega, 0.0, self.plan.dt, n) @ self._interpolated(shares, samples))

    # ----- the feet -----------------------------------------------------------------------------
    def _blend(self, swing: Swing | None, t: float) -> float:
        if swing is None:
            return 0.0
        return float(_smoothstep((t - swing.t_start) / (swing.t_end - swing.t_start)))

    def foot_share(self, index: int, t: float) -> float:
        """How much of foothold ``index``'s offset the foot carries at ``t`` (s): blended in over the
        swing that lands there, 1 while it stands there, blended out over the swing that lifts it."""
        f = self.plan.footholds[index]
        swing_in, swing_out = self._swing_in.get(index), self._swing_out.get(index)
        if swing_in is not None and t < swing_in.t_end:
            return self._blend(swing_in, t)
        if t <= f.t_end + 1e-9 or swing_out is None:
            return 1.0 if t >= f.t_start - 1e-9 or swing_in is None else 0.0
        return 1.0 - self._blend(swing_out, t)

    def foot_offset(self, index: int, t: float) -> tuple[FloatArray, FloatArray]:
        """The offset the foot carries of moved foothold ``index`` at ``t`` (s; world dx, dy m, yaw
        rad) and its rate (per s): in the swing into it, the cubic from its last retarget (or the
        smoothstep from lift-off); else its ``foot_share`` of the offset."""
        entry = self.moved[index]
        swing = self._swing_in.get(index)
        if swing is not None and t < swing.t_end:
            start = max(entry.retarget_t, swing.t_start)
            return _cubic_to_rest(
                start, swing.t_end, entry.retarget_from, entry.retarget_rate, entry.target, t
            )
        return self.foot_share(index, t) * entry.target, np.zeros(3)

    def sole(self, side: str, k: int, planned: tuple[FloatArray, float]) -> tuple[FloatArray, float]:
        """The sole of ``side`` at timeline sample ``k``: the planned one (centre, yaw) with the
        offsets of the moved footholds it lands on, stands on or lifts from."""
        position, yaw = planned
        if not self.moved:
            return position, yaw
        t = k * self.plan.dt
        position = np.array(position, float)
        for index in self.moved:
            if self.plan.footholds[index].side != side:
                continue
            offset, _ = self.foot_offset(index, t)
            position[:2] += offset[:2]
            yaw += float(offset[2])
        return position, yaw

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
* the feet: the swing into ``i`` goes to the moved foothold (the offset blended in over the swing by
  a smoothstep of its phase), the foot stands there, and its next swing blends the offset out.
  The moved foothold is the IRF point ``(x_i + d_x, y_i + d_y)`` in the world, its yaw the path's
  heading there (on an arc a foothold moved along the path turns with it, as the IRF says).

The footholds after the moved one are the commanded walk's; the MPC, planning on the moved boxes,
brings the COM back to them. Pure numpy, no ROS.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.planning.footsteps import FootstepPlan, Swing

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MovedFoothold:
    """Foothold ``index`` moved by ``offset_irf`` (IRF x right, y along the path, m): its world
    offset (m) and yaw change (rad) where it stands."""

    index: int
    offset_irf: FloatArray
    offset_world: FloatArray
    yaw_change_rad: float


def _smoothstep(s: FloatArray | float) -> FloatArray | float:
    """0 -> 1 with zero slope at both ends (the swing's lift-off and touch-down)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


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
    def move(self, index: int, offset_irf: FloatArray) -> MovedFoothold:
        """Move foothold ``index`` by ``offset_irf`` from where the plan put it (IRF, m)."""
        plan, path = self.plan, self.plan.path
        f = plan.footholds[index]
        d = np.asarray(offset_irf, float).reshape(2)
        planned = path.to_world(f.x_irf, f.y_irf)
        moved = path.to_world(f.x_irf + d[0], f.y_irf + d[1])
        turn = float(path.heading(f.y_irf + d[1]) - path.heading(f.y_irf))
        entry = MovedFoothold(index, d, np.asarray(moved - planned, float).reshape(2), turn)
        if not np.any(d):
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
        entry = MovedFoothold(
            moved.index, np.asarray(irf, float) - (f.x_irf, f.y_irf), moved.offset_world, moved.yaw_change_rad
        )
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
        shares, key_t = self._shares_at_keys(index), self._key_t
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

    def sole(self, side: str, k: int, planned: tuple[FloatArray, float]) -> tuple[FloatArray, float]:
        """The sole of ``side`` at timeline sample ``k``: the planned one (centre, yaw) with the
        offsets of the moved footholds it lands on, stands on or lifts from."""
        position, yaw = planned
        if not self.moved:
            return position, yaw
        t = k * self.plan.dt
        position = np.array(position, float)
        for index, entry in self.moved.items():
            if self.plan.footholds[index].side != side:
                continue
            share = self.foot_share(index, t)
            if share > 0.0:
                position[:2] += share * entry.offset_world
                yaw += share * entry.yaw_change_rad
        return position, yaw

"""Touch-downs on contact: a swing foot that meets the floor early ends its single support there.

The plan's swing follows the clock. A swing sole that meets the floor before the plan's landing
(unpushed at 2 km/h 24-28 ms early: the stance leg sags and the stance sole sinks into the soft
contact; after a push or on a floor higher than the plan's, up to a tenth of a second early and
centimetres short of its foothold) is carried on along its swing by the whole-body control while
it carries the robot: it is dragged over the floor, and the plan gives it none of the weight it
has (docs/results.md, "Measured minus commanded ZMP" and "Pushes").

Each cycle, in the last ``touchdown_window_s`` of a single support but its last
``touchdown_min_lead_s``, the swing sole's measured normal force (ankle F/T sensor) is read; from
``touchdown_force_n`` on, the swing has ended where the foot is:

* its foothold moves to the sole's commanded place this cycle (``FootholdShifts.move``, as step
  adjustment moves it), so the support the MPC plans on is the one the robot stands on;
* the walk's timeline moves on to the double support (``TurningWalkPlanner.skip``), so the MPC and
  the weight's hand-over start from the contact, and every later step comes that much sooner.

unless the MPC has no solution from there (the plan's DCM far behind what the boxes from the landing
hold): then the swing goes on on the clock, as without.

This is step-time adaptation of its simplest form (Khadiv et al., "Walking control based on step
timing adaptation", adapt the time as well as the place): only ever shorter, only at a contact, and
part of step adjustment (on with it). The contacts of the walk's own last 45 ms are not taken: ended
there, every step of an unpushed walk was 25 ms shorter than planned, and pushes the walk had
taken with step adjustment alone fell (docs/results.md, "Pushes"). A turn in place and the walk's
last two footholds (on which the standstill after it is built) are not moved, so their swings end on
the clock. A late contact is the contact-aware feet's
(``foot_force.py``): the landing foot keeps being lowered until it carries its share.

Forces in N, times in s, lengths in m.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.control.step_adjuster import SwingClock
from irf_gait_ros.planning.footsteps import SUPPORT_DOUBLE
from irf_gait_ros.planning.planner import TurningWalkPlanner

FloatArray = NDArray[np.float64]


class Touchdown(NamedTuple):
    """A swing ended at its contact: the foot, the foothold it landed on and its move (IRF, m),
    and the control periods the walk's timeline moved on."""

    side: str
    index: int
    moved_irf: FloatArray
    skipped: int


class TouchdownTiming:
    """Ends a swing at its measured early contact (``update``)."""

    def __init__(self, config: Config) -> None:
        control = config.control
        self.force_n = control.touchdown_force_n
        self.window_s = control.touchdown_window_s
        self.min_lead_s = control.touchdown_min_lead_s
        self.step_adjustment = control.step_adjustment
        self._swing_at = SwingClock().at
        self.landings = 0  # swings ended at their contact
        self.skipped = 0  # the control periods those landings saved, in all

    @property
    def enabled(self) -> bool:
        """With step adjustment, of which it is the timing part (its place is the foot's)."""
        return self.step_adjustment and self.force_n > 0.0 and self.window_s > self.min_lead_s

    def update(
        self,
        planner: TurningWalkPlanner,
        normal_forces_n: dict[str, float],
        soles: dict[str, tuple[FloatArray, float]],
    ) -> Touchdown | None:
        """After a cycle, from the soles' normal forces (N) and their commanded places this cycle
        (world centre, m, and yaw): the swing ended at its contact, or None (no early contact)."""
        swing = self._swing_at(planner, planner.t)
        if swing is None or swing.t_end - planner.t > self.window_s + 1e-9:
            return None
        if swing.t_end - planner.t < self.min_lead_s - 1e-9:
            return None  # the walk's own early contact: ended on the clock (the contact-aware feet)
        fs = planner.footsteps
        if normal_forces_n.get(swing.side, 0.0) < self.force_n:
            return None
        if fs.request.in_place or swing.to_index >= len(fs.footholds) - 2:
            return None
        # The first double-support sample of the landing: the plan's, not the swing's rounded end.
        window = fs.support[planner.k : planner.k + round(self.window_s / planner.dt) + 2]
        double = np.flatnonzero(window == SUPPORT_DOUBLE)
        if double.size == 0:
            return None
        f = fs.footholds[swing.to_index]
        landed_irf = fs.path.to_irf(np.asarray(soles[swing.side][0], float)[:2], f.y_irf)
        moved = np.asarray(landed_irf, float) - (f.x_irf, f.y_irf)
        shifts, k = planner.impl.shifts, planner.k
        before = shifts.moved.get(swing.to_index)
        shifts.move(swing.to_index, moved)
        skipped = planner.skip(int(double[0]))
        if planner.feasible(recapture=True):
            # The plan cannot go on from the landing (its DCM far behind what the boxes from there
            # hold: the MPC would run on its last solution): the swing goes on on the clock.
            planner.k = k
            if before is None:
                shifts.moved.pop(swing.to_index, None)
            else:
                shifts.moved[swing.to_index] = before
            return None
        self.landings += 1
        self.skipped += skipped
        return Touchdown(swing.side, swing.to_index, moved, skipped)

"""Step adjustment in the IRF: the swing foot's foothold moved each cycle from the measured DCM.

The DCM offset method (Khadiv, Herzog, Moosavian and Righetti, "Step timing adjustment: a step
toward generating robust gaits", Humanoids 2016, and their "Walking control based on step timing
adaptation", 2020). With the LIP's DCM ``xi = c + cdot / omega`` (m; ``omega = sqrt(g / h)``, Eq 5)
the error against the plan's DCM obeys ``e' = omega (e - d)``, ``d`` the ZMP's offset from the
plan's (m). With the stabilizer holding ``d`` where it holds it now, at touch-down, ``tau``
seconds from now, the error has grown to

    e(T) = d + (e - d) exp(omega tau)                                  (m),

and a foothold moved by ``e(T)`` keeps the DCM's offset from it the plan's: the walk after it is
the planned one, shifted. It is chosen in the IRF, where a turn is straight: ``x`` across the path
(positive to the right), ``y`` along it; the limits are the leg's reach outward and along the walk
and the stance foot inward (``control.step_adjust_*``, ``config/control.yaml``). What the next
stance's ankles take needs no step: only the part of ``e(T)`` beyond ``step_adjust_deadband_m`` is
stepped out (per axis, continuous at the band's edge).

Four things make it work on a robot that is not its model (each measured, ``docs/results.md``,
"Pushes"):

* The error is **observed**, not read: the estimate's DCM jumps 10-30 cm for a few cycles where a
  foot lands, bounces or rolls, and grown by up to ``exp(omega tau)`` = 5 such a jump sent the foot
  tens of cm the wrong way. The observer predicts the error a cycle on from the ZMP the F/T
  sensors measure (Eq 5) and corrects it toward the estimate's over
  ``step_adjust_dcm_time_constant_s``.
* The plan follows the robot **once**, at the first cycle of the double support after a moved
  step: its COM state moves toward the measured one by the share of the error the step took (the
  foothold's offset over the error, per axis), as far as the moved boxes hold it (times the
  foothold's Eq 14 weight from then on). Re-anchored every cycle, the plan's COM moved with
  the estimate's noise, the whole-body control moved the robot with it, and the estimate then
  moved again: with a 2 cm deadband the unpushed walk fell in its third step.
* The foot goes where it is sent **smoothly**: each change retargets the swing from the foot's
  position and velocity (``planning/step_shift.py``); in the swing's last
  ``step_adjust_freeze_s``, or once the swing foot carries load (down early), the foothold holds.
  It changes at most ``step_adjust_max_rate_mps``.

* The plan is **held in its boxes**: a foothold moved far late in a swing leaves the plan's DCM
  where the unmoved walk has it, and Eq 14 then asks of it what no ZMP in the moved boxes gives.
  At the first QP without a solution the plan's DCM moves by Eq 14's weight of the move
  (``FootholdShifts.anticipation``), and the QPs have solutions again (after a 45 N s push forward
  on the r 0.67 m turn the planner ran 194 cycles on its last solution, and the robot fell).

The MPC plans on the moved foothold from the next cycle on (``planning/step_shift.py``); footholds
after it are the commanded walk's. A turn in place has no path to be straight along (its IRF is a
point), so its footholds are not moved; neither are a walk's last two, on which the standstill
after it is built.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.footsteps import SOLE_CLEARANCE_M, Swing
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.robot.interface import CONTACT_FZ_N

FloatArray = NDArray[np.float64]
_OUTWARD = {"left": -1.0, "right": 1.0}  # IRF x (right) of a foot's outward direction


class FeetReading(NamedTuple):
    """What the soles say in one cycle (world, m; N): the measured ZMP placed on the plan minus
    the planned one (None: not measured), the stabilizer's commanded ZMP minus the planned one,
    and each sole's normal force (None: not measured)."""

    zmp_measured_shift: FloatArray | None
    zmp_commanded_shift: FloatArray
    sole_fz: dict[str, float] | None


@dataclass(frozen=True)
class StepDecision:
    """One cycle's choice: foothold ``index`` of the ``side`` foot, moved by ``offset_irf`` (m; IRF
    x right, y along the path) to ``position`` (world x, y, m) and ``yaw`` (rad), touching down
    ``remaining_s`` from now; ``limited``: a limit cut the move the DCM asked for."""

    index: int
    side: str
    offset_irf: FloatArray
    position: FloatArray
    yaw: float
    remaining_s: float
    limited: bool


def _soft_threshold(value: FloatArray, deadband: float) -> FloatArray:
    """Each component moved toward 0 by ``deadband`` (0 within it): continuous at the band's edge."""
    return np.sign(value) * np.maximum(np.abs(value) - deadband, 0.0)


class SwingClock:
    """The swing in progress at a time of a walk (``at``): its swings sorted by lift-off once per
    plan, not every cycle (a long walk has hundreds)."""

    def __init__(self) -> None:
        self._swings: tuple[object, list[float], list[Swing]] | None = None

    def at(self, planner: TurningWalkPlanner, t: float) -> Swing | None:
        """The swing in progress at ``t`` (s), or None in double support."""
        fs = planner.footsteps
        if self._swings is None or self._swings[0] is not fs:
            swings = sorted(fs.swings, key=lambda sw: sw.t_start)
            self._swings = (fs, [sw.t_start for sw in swings], swings)
        _, starts, swings = self._swings
        i = bisect.bisect_right(starts, t) - 1
        if i < 0 or not swings[i].t_start < t < swings[i].t_end:
            return None
        return swings[i]


class StepAdjuster:
    """Chooses the foothold of the swing in progress each cycle (``update``)."""

    def __init__(self, config: Config) -> None:
        c = config.control
        self.enabled = c.step_adjustment
        self.omega = config.robot.omega
        self.dt = config.mpc.control_period_s
        self.deadband = c.step_adjust_deadband_m
        self.max_outward, self.max_forward = c.step_adjust_max_outward_m, c.step_adjust_max_forward_m
        self.max_backward, self.freeze_s = c.step_adjust_max_backward_m, c.step_adjust_freeze_s
        self.max_step_change = c.step_adjust_max_rate_mps * self.dt
        self.foot_width = config.robot.foot_width_m
        self._swing_at = SwingClock().at
        self._stepping: int | None = None  # the moved foothold the swing under way lands on
        # The move of that foothold the plan's DCM already carries (``_hold_plan``), and the plan's
        # QP failures seen so far (``TurningWalkPlanner.fallbacks``).
        self._carried: tuple[int, FloatArray] | None = None
        self._fallbacks: tuple[TurningWalkPlanner | None, int] = (None, 0)
        self._dcm: FloatArray | None = None  # the DCM error, observed (world, m)
        self._planner: TurningWalkPlanner | None = None  # the plan it is measured against
        tau_dcm = c.step_adjust_dcm_time_constant_s
        self.dcm_gain = 1.0 - math.exp(-self.dt / tau_dcm) if tau_dcm > 0.0 else 1.0

    def inward_limit_m(self, planner: TurningWalkPlanner, swing: Swing) -> float:
        """How far the foothold may move toward the stance foot (m): the gap the plan leaves between
        the two soles where the swing foot passes the stance one, less ``SOLE_CLEARANCE_M``."""
        footholds = planner.footsteps.footholds
        landing = footholds[swing.to_index]
        earlier = range(swing.to_index - 1, -1, -1)
        stance = next(footholds[i] for i in earlier if footholds[i].side != swing.side)
        gap = abs(landing.x_irf - stance.x_irf) - self.foot_width
        return max(gap - SOLE_CLEARANCE_M, 0.0)

    def update(
        self,
        planner: TurningWalkPlanner,
        measured: tuple[FloatArray, FloatArray],
        planned: tuple[FloatArray, FloatArray],
        heading: float,
        feet: FeetReading | None = None,
    ) -> StepDecision | None:
        """Move the foothold of the swing in progress from the measured and the planned COM state
        (each (position, velocity), world, m and m/s) at the plan's COM heading ``heading`` (rad),
        and what the feet say (None: the ZMP where the plan puts it, no foot down early).

        The DCM error predicted at touch-down beyond the deadband is stepped out, within the
        limits. Once the moved foot is down, the plan's own COM state follows the robot by the part
        of the error so stepped (the plan follows the robot where it steps with it; the stabilizer
        keeps the rest). None in double support, or when the walk's footholds are not to be moved
        (a turn in place, the walk's last two)."""
        if not self.enabled:
            return None
        t = planner.t
        swing = self._swing_at(planner, t)
        seen_planner, seen = self._fallbacks
        failed = seen_planner is planner and planner.fallbacks > seen  # this cycle's QP had no solution
        self._fallbacks = (planner, planner.fallbacks)
        fs = planner.footsteps
        shifts = planner.impl.shifts
        shifts.forget_before(t)
        feet = feet if feet is not None else FeetReading(None, np.zeros(2), None)
        held = np.asarray(feet.zmp_commanded_shift, float)[:2]
        shift = held if feet.zmp_measured_shift is None else np.asarray(feet.zmp_measured_shift, float)[:2]
        com_error = np.asarray(measured[0], float)[:2] - np.asarray(planned[0], float)[:2]
        vel_error = np.asarray(measured[1], float)[:2] - np.asarray(planned[1], float)[:2]
        error = self._observe(planner, com_error + vel_error / self.omega, shift)  # world
        c, s = math.cos(heading), math.sin(heading)
        to_irf = np.array([[s, -c], [c, s]])  # world (x, y) -> IRF (x right, y along)
        if swing is None or swing.to_index != self._stepping:
            self._follow(planner, planned, to_irf, com_error)
        if swing is None or fs.request.in_place or swing.to_index >= len(fs.footholds) - 2:
            return None
        remaining = swing.t_end - t
        before = shifts.offset(swing.to_index)
        wanted, limited = before, False
        down = feet.sole_fz is not None and feet.sole_fz[swing.side] > CONTACT_FZ_N
        if remaining > self.freeze_s and not down:
            # Eq 5 for the DCM error, e' = omega (e - held) (m/s), from now to touch-down with the
            # ZMP held off the plan's where the stabilizer holds it now (m):
            # e(T) = held + (e - held) exp(omega tau).
            ankles = to_irf @ held
            at_touch_down = ankles + (to_irf @ error - ankles) * math.exp(self.omega * remaining)
            asked = _soft_threshold(at_touch_down, self.deadband)
            wanted = self._limited(planner, swing, asked)
            limited = bool(np.any(np.abs(wanted - asked) > 1e-9))
            wanted = before + np.clip(wanted - before, -self.max_step_change, self.max_step_change)
        moved = shifts.move(swing.to_index, wanted, t)
        self._stepping = swing.to_index if np.any(wanted) else None
        if failed and self._stepping is not None:
            self._hold_plan(planner, swing.to_index, moved.offset_irf, to_irf)
        f = fs.footholds[swing.to_index]
        position = np.array([f.x, f.y]) + moved.offset_world
        return StepDecision(
            swing.to_index, swing.side, wanted, position, f.yaw + moved.yaw_change_rad, remaining, limited
        )

    @property
    def dcm_error_world(self) -> FloatArray | None:
        """The observed DCM error, measured minus planned (world, m; None before the first)."""
        return None if self._dcm is None else self._dcm.copy()

    def _observe(
        self, planner: TurningWalkPlanner, measured: FloatArray, zmp_shift: FloatArray
    ) -> FloatArray:
        """The DCM error (measured minus planned, world, m) filtered by its own dynamics, Eq 5's
        ``e' = omega (e - (p_measured - p_planned))``: predicted a cycle on from the ZMP the F/T
        sensors measure, corrected toward the estimator's by ``dcm_gain``. The estimate's DCM
        jumps 10-30 cm for a cycle or two where a foot lands or rolls (the velocity of anchored
        soles that still slide); the ZMP says where the DCM can go, and a push (a force the model
        does not know) is followed within a few cycles."""
        if self._dcm is None or self._planner is not planner:
            self._planner, self._dcm = planner, measured.copy()
            return self._dcm
        predicted = self._dcm + self.omega * (self._dcm - zmp_shift) * self.dt
        self._dcm = predicted + self.dcm_gain * (measured - predicted)
        return self._dcm

    def _follow(
        self, planner: TurningWalkPlanner, planned: tuple[FloatArray, FloatArray], to_irf: FloatArray,
        com_error: FloatArray,
    ) -> None:  # fmt: skip
        """Once a moved foot is down, the plan's own COM state follows the robot by the share of
        its DCM error the step took, as far as the moved boxes hold it: per IRF axis, the
        foothold's offset over the error then (within 0..1) times the foothold's Eq 14 weight from
        now on (``FootholdShifts.anticipation``: the DCM a plan held in the moved boxes has), the
        COM by that share of its position error and the rest of the DCM's through its velocity.
        (By the whole offset, the plan's DCM was beyond what its boxes can hold: after a 21 N s
        push outward on the r 0.67 m turn no lateral QP had a solution for 0.54 s from the
        landing on.) What the plan does not take, the stabilizer and the next step do."""
        stepping, self._stepping = self._stepping, None
        if stepping is None or self._dcm is None:
            return
        offset, error = self._not_carried(planner, stepping), to_irf @ self._dcm
        weight = planner.impl.shifts.anticipation(stepping, planner.k, self.omega)
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(np.abs(error) > 1e-12, np.clip(offset / error, 0.0, 1.0), 0.0) * weight
        taken = to_irf.T @ (share * error)  # world, m
        com_shift = to_irf.T @ (share * (to_irf @ com_error))
        com = np.asarray(planned[0], float)[:2] + com_shift
        vel = np.asarray(planned[1], float)[:2] + self.omega * (taken - com_shift)
        self._move_plan(planner, com, vel, taken)

    def _not_carried(self, planner: TurningWalkPlanner, index: int) -> FloatArray:
        """Foothold ``index``'s move (IRF, m) less what the plan's DCM already carries of it."""
        offset = planner.impl.shifts.offset(index)
        if self._carried is not None and self._carried[0] == index:
            return offset - self._carried[1]
        return offset

    def _hold_plan(
        self, planner: TurningWalkPlanner, index: int, offset: FloatArray, to_irf: FloatArray
    ) -> None:
        """The plan's QP had no solution with foothold ``index`` moved to ``offset`` (IRF, m): its
        DCM is moved by Eq 14's weight of the move it does not carry yet
        (``FootholdShifts.anticipation``), through its COM velocity, which the moved boxes can
        hold. Its DCM was the unmoved walk's, the stability constraint asked of it what no ZMP in
        the moved boxes gives, and the planner ran on its last solution until the foot was down
        (194 cycles after a 45 N s push forward on the r 0.67 m turn). Only then: a plan's DCM
        moved with every choice pulls the robot along through the whole-body control, and a
        choice made at lift-off, where the estimate and the commanded ZMP jump, confirmed itself
        (a 15 N s push forward then fell)."""
        change = self._not_carried(planner, index)
        weight = planner.impl.shifts.anticipation(index, planner.k, self.omega)
        moved_world = to_irf.T @ (change * weight)
        com, velocity = planner.com_world()
        if self._move_plan(planner, com, velocity + self.omega * moved_world, moved_world):
            self._carried = (index, np.array(offset, float))

    def _move_plan(
        self, planner: TurningWalkPlanner, com: FloatArray, velocity: FloatArray, dcm_moved: FloatArray
    ) -> bool:
        """The plan's own COM state put at ``com``, ``velocity`` (world, m and m/s), and the observed
        DCM error less ``dcm_moved`` (world, m), what the plan's DCM moved by; False, the plan
        unmoved, where the IRF has no coordinates (beyond a turn's centre)."""
        try:
            planner.reanchor_com(com, velocity)
        except InvalidRequestError:
            return False
        if self._dcm is not None:
            self._dcm = self._dcm - dcm_moved
        return True

    def _limited(self, planner: TurningWalkPlanner, swing: Swing, asked: FloatArray) -> FloatArray:
        """``asked`` (IRF offset, m) within the leg's reach and off the stance foot."""
        out = _OUTWARD[swing.side]
        outward = float(np.clip(asked[0] * out, -self.inward_limit_m(planner, swing), self.max_outward))
        along = float(np.clip(asked[1], -self.max_backward, self.max_forward))
        return np.array([outward * out, along])

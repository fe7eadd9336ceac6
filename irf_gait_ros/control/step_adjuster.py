"""Step adjustment in the IRF: the swing foot's foothold moved each cycle from the measured DCM.

The DCM offset method (Khadiv, Herzog, Moosavian and Righetti, "Step timing adjustment: a step
toward generating robust gaits", Humanoids 2016, and their "Walking control based on step timing
adaptation", 2020). With the LIP's DCM ``xi = c + cdot / omega`` (m; ``omega = sqrt(g / h)``, Eq 5)
and the ZMP held at ``p`` over the stance foot, ``xi(t) = p + (xi(t0) - p) exp(omega (t - t0))``. At
touch-down, ``tau`` seconds from now, the DCM error against the plan's has grown to

    e(T) = exp(omega tau) (xi_measured - xi_planned)              (m),

and a foothold moved by ``e(T)`` keeps the DCM's offset from it the plan's: the walk after it
is the planned one, shifted. It is chosen in the IRF, where a turn is straight: ``x`` across the
path (positive to the right), ``y`` along it; the limits are the leg's reach outward and along the
walk and the stance foot inward (``control.step_adjust_*``, ``config/control.yaml``).

What the ankles can take needs no step: the stabilizer moves the ZMP within the stance sole, and
only the error beyond ``step_adjust_deadband_m`` is stepped out (the stepped part is the error
less the deadband, per axis, so the foothold moves continuously). In the swing's last
``step_adjust_freeze_s`` the foothold holds (the foot must land where it is going), and it changes
at most ``step_adjust_max_rate_mps``. The MPC plans on the moved foothold from the next cycle on
(``planning/step_shift.py``); footholds after it are the commanded walk's.

A turn in place has no path to be straight along (its IRF is a point), so its footholds are not
moved; neither are a walk's last two, on which the standstill after it is built.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import InvalidRequestError
from irf_gait_ros.planning.footsteps import SOLE_CLEARANCE_M, Swing
from irf_gait_ros.planning.planner import TurningWalkPlanner

FloatArray = NDArray[np.float64]
_OUTWARD = {"left": -1.0, "right": 1.0}  # IRF x (right) of a foot's outward direction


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
        self._swings: tuple[object, list[float], list[Swing]] | None = None

    def _swing_at(self, planner: TurningWalkPlanner, t: float) -> Swing | None:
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
    ) -> StepDecision | None:
        """Move the foothold of the swing in progress from the measured and the planned COM state
        (each (position, velocity), world, m and m/s) at the plan's COM heading ``heading`` (rad).

        The DCM error beyond the deadband is stepped out: the foothold moves by it grown to
        touch-down, within the limits, and the plan's own COM state moves by the part of the error
        so stepped (the plan follows the robot where it steps with it; the stabilizer keeps the
        rest). None in double support, or when the walk's footholds are not to be moved (a turn in
        place, the walk's last two)."""
        if not self.enabled:
            return None
        t = planner.t
        swing = self._swing_at(planner, t)
        fs = planner.footsteps
        shifts = planner.impl.shifts
        shifts.forget_before(t)
        if swing is None or fs.request.in_place or swing.to_index >= len(fs.footholds) - 2:
            return None
        remaining = swing.t_end - t
        before = shifts.offset(swing.to_index)
        wanted, limited = before, False
        if remaining > self.freeze_s:
            c, s = math.cos(heading), math.sin(heading)
            to_irf = np.array([[s, -c], [c, s]])  # world (x, y) -> IRF (x right, y along)
            com_error = to_irf @ (np.asarray(measured[0], float)[:2] - np.asarray(planned[0], float)[:2])
            vel_error = to_irf @ (np.asarray(measured[1], float)[:2] - np.asarray(planned[1], float)[:2])
            error = com_error + vel_error / self.omega  # the DCM's, IRF
            excess = _soft_threshold(error, self.deadband)
            if np.any(excess):
                growth = math.exp(self.omega * remaining)
                asked = before + growth * excess
                wanted = self._limited(planner, swing, asked)
                limited = bool(np.any(np.abs(wanted - asked) > 1e-9))
                wanted = before + np.clip(wanted - before, -self.max_step_change, self.max_step_change)
                stepped = (wanted - before) / growth  # the DCM error this step takes (IRF, m)
                with np.errstate(divide="ignore", invalid="ignore"):
                    share = np.where(np.abs(error) > 1e-12, np.clip(stepped / error, 0.0, 1.0), 0.0)
                com = np.asarray(planned[0], float)[:2] + to_irf.T @ (share * com_error)
                vel = np.asarray(planned[1], float)[:2] + to_irf.T @ (share * vel_error)
                try:
                    planner.reanchor_com(com, vel)
                except InvalidRequestError:  # no IRF coordinates there (beyond a turn's centre)
                    return None
        moved = shifts.move(swing.to_index, wanted)
        f = fs.footholds[swing.to_index]
        position = np.array([f.x, f.y]) + moved.offset_world
        return StepDecision(
            swing.to_index, swing.side, wanted, position, f.yaw + moved.yaw_change_rad, remaining, limited
        )

    def _limited(self, planner: TurningWalkPlanner, swing: Swing, asked: FloatArray) -> FloatArray:
        """``asked`` (IRF offset, m) within the leg's reach and off the stance foot."""
        out = _OUTWARD[swing.side]
        outward = float(np.clip(asked[0] * out, -self.inward_limit_m(planner, swing), self.max_outward))
        along = float(np.clip(asked[1], -self.max_backward, self.max_forward))
        return np.array([outward * out, along])

"""The planner's state machine between commands and control cycles (no ROS; the node wires it).

States follow ``PlannerStatus``: IDLE (standing), WALKING, DONE (the last walk ended), REJECTED (the
last command was refused; whatever was going on goes on), FAULT (the COM state stopped arriving:
motion stops, the planner stays up and walks again after the state returns and a new command).

Every request is validated before anything changes; a refused request leaves the walk in progress
(or the standstill) untouched. A command during a walk changes the gait from the next step on
(``replan_footsteps``) without stopping. ``halt`` (the ``stop`` service, a cancelled ``walk`` goal)
ends the walk at its next double support with the feet where they land, apart; the next walk then
continues from those footholds. Before a plan is accepted its first steps are planned
ahead open loop, so a speed the support polygon cannot carry is refused up front with the QP's reason.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import MODEL_NAMES, Config
from irf_gait_ros.errors import IrfGaitError, RequestError, StalePlanError
from irf_gait_ros.planning.footsteps import (
    MAX_TURN_PER_STEP_RAD,
    Foothold,
    FootstepPlan,
    halt_footsteps,
    leading_side,
    plan_footsteps,
    replan_footsteps,
    same_kind,
)
from irf_gait_ros.planning.planner import CycleOutput, TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest

FloatArray = NDArray[np.float64]
SoleTargets = dict[str, tuple[FloatArray, float]]  # side -> (sole centre xyz, yaw), world

IDLE, WALKING, DONE, REJECTED, FAULT = 0, 1, 2, 3, 4
STATE_NAMES = {IDLE: "IDLE", WALKING: "WALKING", DONE: "DONE", REJECTED: "REJECTED", FAULT: "FAULT"}
MAX_MODEL_NAME = 16
# How far a new plan is run ahead open loop before it is accepted: a whole first step from a
# standstill; a quarter second for a change mid-walk (the control cycle waits meanwhile).
LOOKAHEAD_STEPS = 1
LOOKAHEAD_MIDWALK_S = 0.25
# A halt stops at the first double support the robot can stop in, at most this many steps later.
HALT_MAX_MORE_STEPS = 2


@dataclass(frozen=True)
class PlannedWalk:
    """A walk planned and checked by ``WalkSession.plan``, for ``WalkSession.adopt``."""

    request: WalkRequest
    footsteps: FootstepPlan
    planner: TurningWalkPlanner
    changes: TurningWalkPlanner | None  # the walk in progress it changes (None: a new walk)
    resume: TurningWalkPlanner | None  # the halted walk it resumes
    changes_at_s: float  # its first new lift-off: it must be adopted before (a change)
    then: WalkRequest | None = None  # a walk of another kind, started where this one stops
    then_footsteps: tuple[FootstepPlan, ...] = ()  # its footsteps from there (handover_footsteps)
    # The same walk from the stance of an earlier landing (``early_at_s``), tried there first: the
    # walk of another kind takes over a step before the feet close (``WalkSession._hand_over``).
    early_at_s: float = math.inf
    early_footsteps: tuple[FootstepPlan, ...] = ()
    closing: str = ""  # the reason the walk closes its feet (``CloseFeet``), when it does
    halting: str = ""  # the reason the walk halts (``Halt``), when it does


@dataclass(frozen=True)
class CloseFeet:
    """What ``WalkSession.plan_close`` plans: the walk in progress ends with its feet together, for
    ``reason`` (a still velocity command); a turn in place at ``turned_rad``, the body yaw its
    command asked for since it started (rad). It is planned like a change (beside a real-time
    cycle too: ``ChangeBeside``), so a stop costs the cycle nothing."""

    reason: str
    turned_rad: float | None = None
    then: WalkRequest | None = None  # a walk of another kind that starts where the feet close


@dataclass(frozen=True)
class Halt:
    """What ``WalkSession.plan_halt`` plans: the walk in progress ends at the first double support
    the robot can stop in, for ``reason`` (the stop service, a canceled goal); planned like a change
    (beside a real-time cycle too: ``ChangeBeside``)."""

    reason: str


@dataclass
class SessionCycle:
    """What one control cycle gives the controller: the setpoint while walking, else standing."""

    walking: bool
    output: CycleOutput | None  # the setpoint while walking
    soles: SoleTargets  # both soles, world
    com: FloatArray  # (3,) COM target, world
    yaw: float  # torso yaw, rad
    message: str = ""  # fallback or completion notes


def command_request(
    defaults: Config,
    steps: int,
    step_length: float,
    step_duration: float,
    radius: float,
    direction: int,
    model: str = "",
) -> WalkRequest:
    """A walk as a TurnCommand (or the walk action) asks for it, in SI units (radius 0 or inf =
    straight, direction +1 left / -1 right, model empty = irf), as a validated WalkRequest, or
    RequestError with a one-line reason."""
    model = model or "irf"
    if len(model) > MAX_MODEL_NAME:
        raise RequestError(f"model name is {len(model)} characters long (at most {MAX_MODEL_NAME})")
    if model not in MODEL_NAMES:
        raise RequestError(f"unknown model {model!r}: use one of {', '.join(MODEL_NAMES)}")
    for name, value in (("step_length", step_length), ("step_duration", step_duration), ("radius", radius)):
        if isinstance(value, float) and math.isnan(value):
            raise RequestError(f"{name} is NaN")
    if radius == 0.0 or (math.isinf(radius) and radius > 0):
        radius = math.inf
    if direction not in (-1, 1) and not math.isinf(radius):
        raise RequestError(f"direction must be +1 (left) or -1 (right), got {direction}")
    try:
        return WalkRequest.from_defaults(
            defaults.gait,
            steps=steps,
            step_length_m=step_length,
            step_duration_s=step_duration,
            radius_m=radius,
            direction="left" if direction == 1 else "right",
            model=model,
        )
    except IrfGaitError as exc:
        raise RequestError(str(exc).replace("gait.", "")) from None


def last_stance(fs: FootstepPlan) -> tuple[Foothold, Foothold, SoleTargets, FloatArray]:
    """Where ``fs`` leaves the robot standing: its last foothold and the other foot's last, their
    soles (world centre and yaw) and their midpoint (world, m)."""
    last = fs.footholds[-1]
    return _stance(last, next(f for f in reversed(fs.footholds) if f.side != last.side))


def _stance(last: Foothold, partner: Foothold) -> tuple[Foothold, Foothold, SoleTargets, FloatArray]:
    """Two footholds as ``last_stance`` gives them: with their soles and their midpoint."""
    soles = {f.side: (np.array([f.x, f.y, 0.0]), f.yaw) for f in (last, partner)}
    return last, partner, soles, 0.5 * (np.array([last.x, last.y]) + np.array([partner.x, partner.y]))


def middle_yaw(a: Foothold, b: Foothold) -> float:
    """The yaw halfway between two soles' (rad)."""
    return a.yaw + 0.5 * float(np.angle(np.exp(1j * (b.yaw - a.yaw))))


# A walk that cannot take over one double support after the closing step (the COM arrives too
# fast for its first footholds: an arc of 0.3 m/s into a turn in place) is tried again with its
# first lift-off this many double supports after, before the walk comes to rest instead.
HANDOVER_LONGER_DOUBLE_SUPPORTS = (2.0, 4.0)


def stance_at(fs: FootstepPlan, t: float) -> tuple[Foothold, Foothold, SoleTargets, FloatArray]:
    """``last_stance`` at the landing at ``t`` (s) of ``fs``: the foothold just landed, the other
    foot's, their soles and their midpoint; IrfGaitError when ``t`` is not in a double support."""
    on = fs.on_ground(t)
    if len(on) != 2 or on[0].side == on[1].side:
        raise IrfGaitError(f"no double support at {t:.3f} s to hand over from")
    return _stance(*sorted(on, key=lambda f: f.t_start, reverse=True))


def handover_footsteps(
    config: Config,
    closing: FootstepPlan,
    request: WalkRequest,
    double_supports: float = 1.0,
    at_s: float | None = None,
) -> list[FootstepPlan]:
    """The footsteps of ``request`` from the feet ``closing`` brings together (or, given ``at_s``,
    from its stance at that landing: one foot ahead of the other), its first lift-off
    ``double_supports`` double supports after: the walk that takes over without a stop
    (``WalkSession._hand_over``), one per foot that may go first. Forward, backward and on arcs
    either may (the one the COM's motion allows is found when the walk takes over); sideways and in
    place the leading foot must (the other would step into it)."""
    last, partner, stand, origin = last_stance(closing) if at_s is None else stance_at(closing, at_s)
    heading = middle_yaw(last, partner)
    ds_t = request.step_duration_s * config.gait.double_support_ratio * double_supports
    natural = leading_side(request)
    fixed = request.sideways or request.in_place
    sides = [natural] if fixed else [natural, "left" if natural == "right" else "right"]
    return [
        plan_footsteps(request, config, tuple(origin), heading, stand=stand, first_lift_s=ds_t, first=first)
        for first in sides
    ]


def _checked_ahead(fresh: Callable[[], TurningWalkPlanner], ahead_s: float) -> TurningWalkPlanner:
    """A planner from ``fresh``, once one from it has planned ``ahead_s`` (s) ahead open loop
    without an MPC fallback; else RequestError with the QP's reason."""
    probe = fresh()
    horizon = probe.k + round(ahead_s / probe.dt)
    while not probe.done and probe.k < horizon:
        out = probe.cycle()
        if out.fallback:
            raise RequestError(f"the support polygon cannot carry this walk: {out.fallback}")
    return fresh()


class WalkSession:
    """One robot's walking: the current plan, the standstill pose, faults."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.state = IDLE
        self.planner: TurningWalkPlanner | None = None
        self.message = "standing"
        self.steps_done = 0
        self._origin = np.zeros(2)
        self._heading = 0.0
        self._stand_soles = self._side_by_side(self._origin, self._heading)
        self._halted = False  # the walk in progress is ending at its next double support
        # A walk halted with the feet apart: the next one continues from its footholds (and state).
        self._resume: TurningWalkPlanner | None = None
        self._steps_before = 0  # steps of the halted walk a resumed plan starts with (not this walk's)
        # A change just taken over mid-walk, until its first cycle: the walk it replaced and what
        # ``adopt`` changed besides (``_session_flags``), to go back to (``cycle``).
        self._before_change: tuple[TurningWalkPlanner, tuple] | None = None
        self.refused_change = ""  # why the last change was given up at its first cycle ("": none)
        # Standing on soles that are not the standing pose's (a turn in place ends wider): the next
        # walk starts from them. None: side by side at the hip width about the origin.
        self._stand_feet: SoleTargets | None = None
        # A walk of another kind asked for during a walk (another walk angle, a turn in place): the
        # walk in progress closes its feet and stops, and this one starts from there.
        self.queued: WalkRequest | None = None
        self._steps_earlier = 0  # steps of the walks this one continues without a stop (a chain)
        self._handing_over = False  # the queued walk may still take over without a stop
        self._queued_for: WalkRequest | None = None  # the queued walk whose footsteps are planned
        self._last_yaw = 0.0  # the torso yaw of the last cycle, rad
        # Where a walk took over without a stop: (its planner, the torso yaw offset, samples to fade).
        self._yaw_carry: tuple[TurningWalkPlanner, float | None, int] | None = None
        self._queued_footsteps: list[FootstepPlan] | None = None
        # The queued walk from an earlier landing's stance: (that landing's time, its footsteps).
        self._early: tuple[float, list[FootstepPlan]] | None = None

    @property
    def walking(self) -> bool:
        return self.state == WALKING and self.planner is not None

    @property
    def halted_walk(self) -> TurningWalkPlanner | None:
        """The walk halted with the feet apart that the next request continues (None: none)."""
        return self._resume

    def for_planning(self, walk_in_progress: TurningWalkPlanner | None) -> WalkSession:
        """A shallow copy of this session that ``plan`` reads, to plan in another process: the walk
        in progress replaced by ``walk_in_progress`` (a snapshot taken in the cycle's thread) when
        given, and without the walks kept for this session's own cycles (each would be sent whole)."""
        sent = copy.copy(self)
        sent._before_change, sent._yaw_carry, sent._queued_footsteps = None, None, None
        sent._early = None
        if walk_in_progress is not None:
            sent.planner = walk_in_progress
        return sent

    @property
    def feet_apart(self) -> bool:
        """Standing after a halt with one foot ahead of the other (no re-anchoring then: the next
        walk continues from the footholds)."""
        return (self._resume is not None or self._stand_feet is not None) and not self.walking

    # ----- requests ---------------------------------------------------------------------------
    def anchor(self, origin: FloatArray, heading: float) -> None:
        """Re-anchor the standstill where the robot measures itself (the soles' midpoint (x, y), m,
        and heading, rad, in the world): the next walk starts there, so the drift of one walk does
        not add to the next. Only while not walking; the standing pose moves rigidly with it."""
        if self.walking or self.feet_apart:
            return
        if not (np.all(np.isfinite(origin)) and math.isfinite(heading)):
            return
        self._origin = np.asarray(origin, float)[:2].copy()
        self._heading = float(heading)
        self._stand_soles = self._side_by_side(self._origin, self._heading)

    def request(self, request: WalkRequest) -> str:
        """Accept (start or change a walk) or raise RequestError; returns the status message. A
        change starts at a lift-off after the next cycle (one that lifts now is under way)."""
        lead = self.planner.dt if self.walking else 0.0
        return self.adopt(self.plan(request, lead_s=lead))

    def plan(
        self,
        request: WalkRequest,
        base: TurningWalkPlanner | None = None,
        lead_s: float = 0.0,
    ) -> PlannedWalk:
        """The walk ``request`` asks for, planned and checked from the session's present, without
        changing the session (``adopt`` takes it); RequestError when it is refused. It reads the
        walk in progress only through a snapshot (``base``: one the caller took from the control
        cycle's thread, or taken here), so it may run beside the control cycle: a change planned
        while the robot walks on (``ros/planner_node.py``). A change starts at the first lift-off
        at least ``lead_s`` (s) after the snapshot: planned beside the cycle, it must be ready
        before then (``adopt``), and a lift-off nearer than the planning takes is one it would
        miss."""
        if self.state == FAULT:
            raise RequestError(f"planner is in FAULT ({self.message}); waiting for the COM state")
        live = self.planner
        walking = live is not None and self.state == WALKING and not live.done
        if request.path is not None and (walking or self._resume is not None):
            raise RequestError("a path is walked from a standstill with the feet side by side: stop first")
        if walking and not same_kind(live.footsteps.request, request):
            return self._plan_after_stop(live, request, base, lead_s)
        resume = None if walking else self._resume
        stand = self._stand_feet
        # A velocity command's walk starts sooner from rest (``request.start_s``); from feet another
        # walk has just left (halted, or closed to change its kind) the whole standstill's double
        # support comes first, as the walk's motion may still be in them.
        after_walk = resume is not None or stand is not None
        start = self.config.gait.start_duration_s if after_walk else request.start_s(self.config.gait)
        if resume is not None and not same_kind(resume.footsteps.request, request):
            resume, stand = None, self._stand_soles  # afresh, from the feet where they are
        base = (base or live.snapshot()) if walking else None
        try:
            if base is not None:
                footsteps = replan_footsteps(base.footsteps, base.t + lead_s, request, keep_until_s=base.t)
            elif resume is not None:
                footsteps = replan_footsteps(
                    resume.footsteps, resume.t, request, first_lift_s=start, keep_until_s=resume.t
                )
            else:
                origin = tuple(self._origin)
                footsteps = plan_footsteps(
                    request, self.config, origin, self._heading, stand=stand, first_lift_s=start
                )
            planner = self._checked_planner(request, footsteps, base if base is not None else resume, start)
        except RequestError:
            raise
        except IrfGaitError as exc:
            raise RequestError(str(exc)) from None
        # Until its first new lift-off the changed walk is the walk in progress: it can take over
        # at any cycle before then.
        changes_at = math.inf
        if base is not None:
            after = base.t + lead_s + 1e-9
            changes_at = next((sw.t_start for sw in footsteps.swings if sw.t_start > after), math.inf)
        return PlannedWalk(request, footsteps, planner, live if walking else None, resume, changes_at)

    def _plan_after_stop(
        self,
        live: TurningWalkPlanner,
        request: WalkRequest,
        base: TurningWalkPlanner | None,
        lead_s: float,
    ) -> PlannedWalk:
        """A walk of another kind than the one in progress: that walk closes its feet with its next
        step (a walk angle, or a turn in place, changes the COM path's heading, which one path
        cannot), and ``request`` starts from those feet (``queued``, ``_hand_over``). Planned from
        ``base`` (a snapshot of the walk, or taken here), as any change."""
        closing = live.footsteps.request
        base = base or live.snapshot()

        def plan(steps: int) -> PlannedWalk:
            return self.plan(dataclasses.replace(closing, steps=steps), base, lead_s)

        planned = self._closing(plan)
        try:
            ahead = tuple(handover_footsteps(self.config, planned.footsteps, request))
        except IrfGaitError as exc:
            raise RequestError(f"the walk after the feet close cannot be planned: {exc}") from None
        planned = dataclasses.replace(planned, then=request, then_footsteps=ahead)
        return self._with_early_handover(planned, base.t + lead_s)

    def _with_early_handover(self, planned: PlannedWalk, after_s: float) -> PlannedWalk:
        """``planned`` (a walk closing its feet for ``planned.then``) with ``then`` planned also
        from the stance of its first landing after ``after_s`` (s), when that is not its last: the
        walk of another walk angle (a reversal too) tries to take over there, a step before the feet
        close. Where it cannot
        (no plan from that stance, or no MPC solution when the robot gets there), the walk closes
        its feet and hands over then, as before."""
        # Not into or out of a turn in place: its stances are feet turned apart, and taken over at a
        # landing mid-turn the new walk reached its velocity later than from the closed feet at
        # some moments of the step (an arc into a turn in place asked early in a swing: 3.4-3.6
        # steps against 1.4-1.6; docs/results.md).
        if planned.then is None or planned.then.in_place or planned.footsteps.request.in_place:
            return planned
        landings = [sw.t_end for sw in planned.footsteps.swings if sw.t_end > after_s + 1e-9]
        if len(landings) < 2:
            return planned
        early: list[FootstepPlan] = []
        # One double support before the first lift-off, or the longer ones the closed handover
        # tries too.
        for double_supports in (1.0, *HANDOVER_LONGER_DOUBLE_SUPPORTS):
            try:
                early += handover_footsteps(
                    self.config, planned.footsteps, planned.then, double_supports, at_s=landings[0]
                )
            except IrfGaitError:
                break
        if not early:
            return planned
        return dataclasses.replace(planned, early_at_s=landings[0], early_footsteps=tuple(early))

    @staticmethod
    def _closing(plan: Callable[[int], object]) -> object:
        """``plan(steps)`` for the fewest steps, one or more, that bring the feet together: one when
        the robot can stop there, another when the COM moves too fast for that foot (a sideways
        walk whose next foot was to step out, say)."""
        for steps in range(1, HALT_MAX_MORE_STEPS + 1):
            try:
                return plan(steps)
            except RequestError:
                continue
        return plan(HALT_MAX_MORE_STEPS + 1)

    def adopt(self, planned: PlannedWalk) -> str:
        """Take a walk from ``plan``: it continues from the walk in progress as it is now (or
        starts); StalePlanError when the walk it was planned from has changed or has come too near
        the change's first new step meanwhile (plan it again from now)."""
        walking = planned.changes is not None
        self._before_change = None
        if walking:
            live = self.planner
            if live is not planned.changes or self.state != WALKING or self._halted:
                raise StalePlanError("the walk changed while this change was planned")
            if live.t + live.dt > planned.changes_at_s - 1e-9:
                raise StalePlanError("the change was planned too late for the next step")
            planned.planner.continue_from(live)
            # Its QPs are the walk's it takes over, warm: both are cycled in this thread only.
            planned.planner.impl.take_solvers(live.impl)
            self._before_change = (live, self._session_flags())
        elif self.walking or self._resume is not planned.resume:
            raise StalePlanError("the walk changed while this walk was planned")
        request, footsteps = planned.request, planned.footsteps
        resume = planned.resume
        self.queued = planned.then
        self._queued_for, self._queued_footsteps = planned.then, list(planned.then_footsteps) or None
        self._handing_over = planned.then is not None
        now = self.planner.t if walking else -math.inf
        early = planned.early_footsteps and now < planned.early_at_s - 1e-9
        self._early = (planned.early_at_s, list(planned.early_footsteps)) if early else None
        self._stand_feet = None
        self.planner = planned.planner
        self.state = WALKING
        self._halted = False
        self._resume = None
        if not walking:
            self._steps_before = len(resume.footsteps.swings) if resume is not None else 0
        self.message = (
            f"{'changed' if walking else 'walking'}: {self._walk_message(footsteps.request, request)}"
        )
        if not walking:
            self._steps_earlier = 0
        if planned.then is not None and not planned.closing:
            self.message = f"stopping to change the kind of walk: {self.message}"
        if planned.closing:
            self.message = f"closing the feet ({planned.closing}): {self.message}"
        if planned.halting:
            self._halted = True
            self.message = self._halt_message(planned.halting, planned.changes, planned.planner)
        return self.message

    # What ``adopt`` sets besides the planner: saved as a walk in progress had it, and restored when
    # the change is given up at its first cycle (``cycle``).
    _ADOPTED_FLAGS = (
        "message", "queued", "_queued_for", "_queued_footsteps", "_handing_over", "_early", "_stand_feet",
        "_halted",
    )  # fmt: skip

    def _session_flags(self) -> tuple:
        return tuple(getattr(self, name) for name in self._ADOPTED_FLAGS)

    def _restore_flags(self, flags: tuple) -> None:
        for name, value in zip(self._ADOPTED_FLAGS, flags, strict=True):
            setattr(self, name, value)

    @staticmethod
    def _walk_message(g: WalkRequest, request: WalkRequest) -> str:
        """The walk ``g`` (as walked: the steps may have been shortened for the turn) that
        ``request`` asked for, in words."""
        radius = "straight" if math.isinf(g.radius_m) else f"r={g.radius_m:g} m {g.direction}"
        if g.path is not None:
            radius = f"along a path of {len(g.path)} waypoints (tightest r={g.radius_m:g} m)"
        shortened = (
            f" (shortened from {request.step_length_m:g} m: the hip yaw turns at most "
            f"{MAX_TURN_PER_STEP_RAD} rad per step)"
            if g.step_length_m < request.step_length_m
            else ""
        )
        if g.in_place:
            radius = f"turning in place by {g.turn_in_place_rad:g} rad per step"
        elif g.walk_angle_rad != 0.0:
            radius += f", walk angle {g.walk_angle_rad:.3g} rad"
        return (
            f"{g.steps} steps of {g.advance_m:g} m{shortened} in {g.step_duration_s:g} s, {radius}, "
            f"model {g.model}"
        )

    def _checked_planner(
        self,
        request: WalkRequest,
        footsteps: FootstepPlan,
        previous: TurningWalkPlanner | None,
        start_s: float,
    ) -> TurningWalkPlanner:
        """A planner on ``footsteps`` continuing from ``previous`` (a snapshot of the walk in
        progress, or the halted walk it resumes), checked a few steps ahead; ``start_s``: the
        double support before the first lift-off of a walk from a standstill."""

        def fresh() -> TurningWalkPlanner:
            planner = TurningWalkPlanner(self.config, footsteps.request, footsteps)
            if previous is not None:
                planner.continue_from(previous)
            return planner

        midwalk = previous is not None and previous is not self._resume
        ahead = LOOKAHEAD_MIDWALK_S if midwalk else start_s + LOOKAHEAD_STEPS * request.step_duration_s
        return _checked_ahead(fresh, ahead)

    def close_feet(
        self, reason: str, then: WalkRequest | None = None, turned_rad: float | None = None
    ) -> bool:
        """End the walk with the feet together (a still velocity command; ``then``: a walk of
        another kind starts from there). One more step closes them; a turn in place given
        ``turned_rad`` (the body yaw its command asked for since the walk started, rad) takes two,
        to end at that yaw. A walk already closing (its last step lifted or next) just finishes;
        False when there is no walk."""
        self.queued = None
        if not self.walking or self.planner.done:
            return False
        planned = self.plan_close(CloseFeet(reason, turned_rad, then), lead_s=self.planner.dt)
        if planned is not None:
            self.adopt(planned)
        else:
            self.message = f"closing the feet ({reason}): {self.message}"
        self.queued = then
        self._handing_over = then is not None
        return True

    def plan_close(
        self, close: CloseFeet, base: TurningWalkPlanner | None = None, lead_s: float = 0.0
    ) -> PlannedWalk | None:
        """The walk in progress closing its feet (``close``), planned as ``plan`` plans a change
        (from ``base``, a snapshot, at the first lift-off ``lead_s`` after it) for ``adopt``: one
        more step closes them, or more when the COM is too fast to stop over that foot; a turn in
        place given ``close.turned_rad`` takes two, to end at that yaw. None when the walk closes
        anyway (its last step has lifted or lifts next); RequestError when there is no walk."""
        live = base or (self.planner.snapshot() if self.walking else None)
        closing = self._closing_walk(close, live)
        if closing is None:
            return None
        walk, least = closing

        def plan(steps: int) -> PlannedWalk:
            return self.plan(dataclasses.replace(walk, steps=steps + least - 1), live, lead_s)

        # The walk after it waits for the feet to close (``queued``, ``_start_queued``): only a
        # turn in place closes for one, which ``_with_early_handover`` leaves to its closed feet.
        return dataclasses.replace(self._closing(plan), closing=close.reason, then=close.then)

    def needs_closing_plan(self, close: CloseFeet) -> bool:
        """Whether closing the feet needs a walk planned (``plan_close``): not when the walk's last
        step has lifted or lifts next. RequestError when there is no walk."""
        return self._closing_walk(close, self.planner if self.walking else None) is not None

    def _closing_walk(
        self, close: CloseFeet, live: TurningWalkPlanner | None
    ) -> tuple[WalkRequest, int] | None:
        """The walk that closes ``live``'s feet (its steps still to set) and the fewest steps it
        takes, or None when ``live`` closes them anyway."""
        if live is None or live.done or not self.walking:
            raise RequestError("no walk to close the feet of")
        walk = live.footsteps.request
        turn_end = close.turned_rad if walk.in_place else None
        least = 2 if turn_end is not None else 1
        upcoming = [sw for sw in live.footsteps.swings if sw.t_start > live.t + 1e-9]
        if len(upcoming) <= least:
            return None
        return dataclasses.replace(walk, in_place_end_rad=turn_end), least

    def halt(self, reason: str) -> bool:
        """End the walk at the first double support the robot can stop in: the swing in progress
        lands and no step follows, or, when the COM is too fast to stop over that foot (the MPC finds
        no ZMP inside the support that captures it), one more step, and so on; a walk already taking
        its closing step just finishes. False when there is no walk to halt."""
        if not self.walking or self.planner.done:
            return False
        if self._halted:
            return True
        previous = self.planner
        halted = self._halted_planner(previous, previous.t)
        if halted is not None:
            self.planner = halted
        self._halted = True
        self.message = self._halt_message(reason, previous, self.planner)
        return True

    def plan_halt(
        self, halt: Halt, base: TurningWalkPlanner | None = None, lead_s: float = 0.0
    ) -> PlannedWalk | None:
        """The walk in progress halting (``halt``), planned as ``plan`` plans a change (from
        ``base``, a snapshot, keeping the swings started ``lead_s`` after it) for ``adopt``, which
        must take it before the walk's next lift-off after then. None when there is nothing to
        plan: the walk's own end comes first, or no stop can be carried from here (``halt``
        leaves such a walk to end as planned)."""
        if not self.walking or self.planner.done:
            raise RequestError("no walk to halt")
        previous = base or self.planner.snapshot()
        t = previous.t + lead_s
        planner = self._halted_planner(previous, t)
        if planner is None:
            return None
        changes_at = next((sw.t_start for sw in previous.footsteps.swings if sw.t_start > t + 1e-9), math.inf)
        fs = planner.footsteps
        return PlannedWalk(fs.request, fs, planner, self.planner, None, changes_at, halting=halt.reason)

    def plan_halt_needed(self) -> bool:
        """Whether halting the walk in progress needs a walk planned: not when it is already
        halting, or its last swing has started (its own end comes first)."""
        if not self.walking or self.planner.done or self._halted:
            return False
        live = self.planner
        return any(sw.t_start > live.t + 1e-9 for sw in live.footsteps.swings)

    def _halted_planner(self, previous: TurningWalkPlanner, t: float) -> TurningWalkPlanner | None:
        """``previous`` halted at the first double support after ``t`` (s) it can stop in: the
        swing in progress lands and no step follows, or, when the COM is too fast to stop over that
        foot (the MPC finds no ZMP inside the support that captures it), one more step, and so on.
        None when the walk's own end comes first, or no stop holds."""
        for more in range(HALT_MAX_MORE_STEPS + 1):
            footsteps = halt_footsteps(previous.footsteps, t, more, keep_until_s=previous.t)
            if len(footsteps.swings) >= len(previous.footsteps.swings):
                return None  # the walk's own end comes first: let it finish
            planner = TurningWalkPlanner(self.config, footsteps.request, footsteps)
            planner.continue_from(previous)
            if planner.feasible():
                continue  # too fast to stop over that foot: one more step
            return planner
        return None

    @staticmethod
    def _halt_message(reason: str, previous: TurningWalkPlanner, planner: TurningWalkPlanner) -> str:
        started = sum(1 for sw in previous.footsteps.swings if sw.t_start <= previous.t + 1e-9)
        after = len(planner.footsteps.swings) - started
        return f"stopping ({reason}): {after} more step{'s' if after != 1 else ''} land, then the walk ends"

    # ----- cycles -----------------------------------------------------------------------------
    def standing(self) -> SessionCycle:
        """The standstill: feet side by side, the COM over their middle at the COM height."""
        com = np.array([*self._origin, self.config.robot.com_height_m])
        return SessionCycle(False, None, self._stand_soles, com, self._heading)

    def cycle(self, periods: int = 1) -> SessionCycle:
        """One control period (``periods`` of them, with one plan: ``TurningWalkPlanner.cycle``):
        the next setpoint while walking, the standing pose otherwise."""
        if self.state != WALKING or self.planner is None:
            return self.standing()
        height = self.config.robot.com_height_m
        planner = self.planner
        before, self._before_change = self._before_change, None
        try:
            out = planner.cycle(periods)
        except IrfGaitError as exc:
            if before is None:
                raise
            # A change was checked from the walk as it was when it was asked for; taken over later
            # (planned beside a cycle on a loaded machine), it may not be carried from where the
            # walk is now (its MPC has no solution). The walk in progress goes on, as it was: it
            # was not cycled since, so it catches up on this cycle's periods.
            planner, flags = before
            self._restore_flags(flags)  # a halt given up is not halting: a stop asked again halts
            self.planner = planner
            self.refused_change = f"the change cannot be carried from where the walk is now ({exc})"
            out = planner.cycle(periods)
        fs = planner.footsteps
        soles = planner.soles_at(planner.k)
        self.steps_done = self._steps_earlier + fs.swings_ended(out.t) - self._steps_before
        message = out.fallback and f"MPC fallback to the previous solution: {out.fallback}"
        landed = out.t >= fs.swings[-1].t_end - 1e-9 if fs.swings else False
        early = self._early
        if early is not None and self.queued is not None and not planner.done and out.t >= early[0] - 1e-9:
            self._early = None  # tried once, at that landing
            message = self._hand_over(planner, early[1]) or message
        elif self.queued is not None and self._handing_over and not planner.done and landed:
            message = self._hand_over(planner) or message
        if planner.done:
            self._finish(fs)
            if self.queued is not None:
                message = self._start_queued() or message
        # The torso faces the body's heading: the COM path's minus the walk angle (0 on the
        # paper's walks, where it is the path heading).
        yaw = out.alpha - fs.body_offset_at(planner.k)
        yaw = self._carried_yaw(planner, yaw)
        return SessionCycle(True, out, soles, np.array([out.com[0], out.com[1], height]), yaw, message)

    def _carried_yaw(self, planner: TurningWalkPlanner, yaw: float) -> float:
        """The torso's yaw without a jump where a walk takes over without a stop: on an arc the
        torso faces the path's heading at the COM, which is behind the feet the new walk starts
        from; the difference (up to a few hundredths of a radian) fades out over the new walk's
        first double support."""
        if self._yaw_carry is not None and self._yaw_carry[0] is planner:
            _, carry, fade = self._yaw_carry
            if carry is None:  # the new walk's first cycle
                carry = float(np.angle(np.exp(1j * (self._last_yaw - yaw))))
                self._yaw_carry = (planner, carry, fade)
            yaw += carry * max(0.0, 1.0 - planner.k / fade)
            if planner.k >= fade:
                self._yaw_carry = None
        self._last_yaw = yaw
        return yaw

    def _hand_over(self, live: TurningWalkPlanner, early: list[FootstepPlan] | None = None) -> str:
        """The walk closing its feet for a walk of another kind has landed its last step: that walk
        starts now from those feet, one double support before its first lift-off, with the COM and
        ZMP where they are (``continue_across``): no stop in between. Its footsteps were planned
        with the closing step (``handover_footsteps``, beside the control cycle in real time); here
        only its planner is built and its first moments checked. When it cannot be carried from
        this state (no MPC solution), the walk in progress comes to rest and the new one starts
        from the standstill (``_start_queued``). Given ``early`` (the walk planned from the stance
        of a landing before the last: ``_with_early_handover``), it is tried at that landing; when it
        cannot be carried the walk goes on closing its feet, and hands over at their close."""
        request = self.queued
        if early is not None:
            planner = self._first_carried(live, early)
        else:
            planner = self._closed_hand_over(live, request)
        if planner is None:
            return ""  # not from here: the walk closes its feet, or comes to rest and starts again
        self.queued = None
        self._steps_earlier = self.steps_done
        self._steps_before = 0
        self.planner = planner
        first_lift = planner.footsteps.swings[0].t_start if planner.footsteps.swings else planner.dt
        self._yaw_carry = (planner, None, max(1, round(first_lift / planner.dt)))
        self.message = f"changed without stopping: {self._walk_message(planner.footsteps.request, request)}"
        return ""

    def _closed_hand_over(self, live: TurningWalkPlanner, request: WalkRequest) -> TurningWalkPlanner | None:
        """The planner of ``request`` taking over ``live`` where its feet closed (``_hand_over``):
        one double support before its first lift-off, or two or four; None when none is carried."""
        self._handing_over = False  # tried once per walk: after that it comes to rest first
        plans = self._queued_footsteps if self._queued_for is request else None
        if plans is None:
            try:
                plans = handover_footsteps(self.config, live.footsteps, request)
            except IrfGaitError:
                return None
        planner = self._first_carried(live, plans)
        for double_supports in HANDOVER_LONGER_DOUBLE_SUPPORTS:
            if planner is not None:
                break
            try:
                longer = handover_footsteps(self.config, live.footsteps, request, double_supports)
            except IrfGaitError:
                break
            planner = self._first_carried(live, longer)
        return planner

    def _first_carried(
        self, live: TurningWalkPlanner, plans: list[FootstepPlan]
    ) -> TurningWalkPlanner | None:
        """The planner of the first of ``plans`` that takes over ``live`` (``_carried``), or None."""
        for footsteps in plans:
            planner = self._carried(live, footsteps)
            if planner is not None:
                return planner
        return None

    def _carried(self, live: TurningWalkPlanner, footsteps: FootstepPlan) -> TurningWalkPlanner | None:
        """A planner on ``footsteps`` taking over ``live``'s COM and ZMP, when its first moments
        (its double support and a quarter second, planned ahead) have an MPC solution; else None."""
        first_lift = footsteps.swings[0].t_start if footsteps.swings else 0.0

        def fresh() -> TurningWalkPlanner:
            planner = TurningWalkPlanner(self.config, footsteps.request, footsteps)
            planner.continue_across(live)
            return planner

        try:
            return _checked_ahead(fresh, first_lift + LOOKAHEAD_MIDWALK_S)
        except IrfGaitError:
            return None

    def _start_queued(self) -> str:
        """Start the walk queued behind the one just ended; the reason when it is refused."""
        queued, self.queued = self.queued, None
        earlier = self.steps_done
        try:
            self.request(queued)
            self._steps_earlier = earlier
        except RequestError as exc:
            self.state = REJECTED
            self.message = f"the next walk was refused: {exc}"
            return self.message
        return ""

    def _finish(self, fs: FootstepPlan) -> None:
        """The walk is over: stand on its last two footholds (side by side after a closing step,
        one ahead of the other after a halt, when the next walk continues from them)."""
        last, partner, actual, self._origin = last_stance(fs)
        apart = not last.beside(partner)
        if apart:
            self._heading = middle_yaw(last, partner)
            self._stand_soles = actual
            self._resume = self.planner
        else:
            self._heading = last.yaw
            # Side by side at the hip width (any walk's closing step but a turn in place's).
            width = abs(last.left_m - partner.left_m)
            nominal = last.fwd_m == partner.fwd_m == 0.0 and abs(width - self.config.robot.hip_width_m) < 1e-9
            self._stand_soles = self._side_by_side(self._origin, self._heading) if nominal else actual
            self._stand_feet = None if nominal else actual
        self.state = DONE
        halted = "stopped" if self._halted else "done"
        self.message = f"{halted}: {self.steps_done} steps" + (" (feet apart)" if apart else "")
        self._halted = False

    def _side_by_side(self, centre: FloatArray, heading: float) -> dict[str, tuple[FloatArray, float]]:
        half = self.config.robot.hip_width_m / 2
        left = np.array([-math.sin(heading), math.cos(heading)]) * half
        return {
            "left": (np.array([*(centre + left), 0.0]), heading),
            "right": (np.array([*(centre - left), 0.0]), heading),
        }

    # ----- faults -----------------------------------------------------------------------------
    def fault(self, reason: str) -> None:
        """Stop commanding motion; the robot is held where the plan is now (it stops walking)."""
        if self.state == WALKING and self.planner is not None:
            soles = self.planner.soles_at(self.planner.k)
            left, right = soles["left"], soles["right"]
            self._stand_soles = {
                "left": (left[0] * [1, 1, 0], left[1]),
                "right": (right[0] * [1, 1, 0], right[1]),
            }
            com, _ = self.planner.com_world()
            self._origin, self._heading = com, self.planner.heading()
        self.planner = None
        self._resume = None
        self._halted = False
        self._before_change = None
        self.state = FAULT
        self.message = reason

    def recover(self) -> None:
        """The COM state is back: accept commands again (standing until one comes)."""
        if self.state == FAULT:
            self.state = IDLE
            self.message = "COM state is back; standing, waiting for a command"

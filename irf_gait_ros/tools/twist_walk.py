"""Walks driven by velocity commands offline: ``--twist`` and ``--twist-schedule`` (issue 20).

A schedule is a list of ``(t_s, Twist)``: each command holds from its time until the next, the last
until ``--steps`` have been walked. The closed loop (``sim_run.ClosedLoop``) hands each command to the
robot's controller at its time, as the planner node does with ``cmd_vel``: a change of speed or turn
takes over from the next step; a change of walk angle, or to or from a turn in place, closes the
feet and starts from there (``WalkSession``); a still command closes the feet and ends the walk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from irf_gait_ros.config import Config, read_number_rows
from irf_gait_ros.errors import ConfigError, RequestError
from irf_gait_ros.planning.footsteps import SUPPORT_DOUBLE, SUPPORT_NAMES, FootstepPlan
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.twist import CLOSE, WALK, Twist, command_action, saturate, twist_request

# The first steps of a command are its transient; the tracking is measured after them.
TRANSIENT_STEPS = 2
# A velocity walked "at" its command (issue 20): within 15 % of it or these floors, whichever is
# larger, per body-frame axis (vx, vy in m/s, wz in rad/s).
TRACKING_SHARE = 0.15
TRACKING_FLOORS = (0.03, 0.03, 0.05)


def within_tracking(measured: list[float], cmd: list[float]) -> bool:
    """Whether a body-frame velocity ``measured`` is within the tracking tolerance of ``cmd``."""
    return all(
        abs(m - c) <= max(TRACKING_SHARE * abs(c), floor)
        for m, c, floor in zip(measured, cmd, TRACKING_FLOORS, strict=True)
    )


def _body_velocity(t: np.ndarray, base_pos: np.ndarray, base_yaw: np.ndarray, a: int, b: int) -> list[float]:
    """The pelvis's body-frame velocity (vx, vy averaged, m/s) and yaw rate (rad/s) from sample
    ``a`` to ``b`` (ground truth)."""
    velocity = np.diff(base_pos[a : b + 1, :2], axis=0) / np.diff(t[a : b + 1])[:, None]
    yaw = base_yaw[a:b]
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = velocity[:, 0], velocity[:, 1]
    turned = float(np.unwrap(base_yaw[a : b + 1])[-1] - np.unwrap(base_yaw[a : b + 1])[0])
    return [float((c * vx + s * vy).mean()), float((-s * vx + c * vy).mean()), turned / float(t[b] - t[a])]


def read_schedule(path: Path) -> list[tuple[float, Twist]]:
    """Rows ``t_s,vx,vy,wz`` (s, m/s, m/s, rad/s); a header line, blank lines and ``#`` comments are
    skipped. Times start at 0 and increase; every value is finite."""
    rows: list[tuple[float, Twist]] = []
    for number, (t, vx, vy, wz) in read_number_rows(path, "--twist-schedule", 4, "'t_s,vx,vy,wz'"):
        if not all(math.isfinite(v) for v in (t, vx, vy, wz)):
            raise ConfigError(f"--twist-schedule {path}: line {number} has a value that is not finite")
        if rows and t <= rows[-1][0]:
            raise ConfigError(f"--twist-schedule {path}: line {number}: times must increase")
        rows.append((t, Twist(vx, vy, wz)))
    if not rows:
        raise ConfigError(f"--twist-schedule {path}: no t_s,vx,vy,wz row")
    if rows[0][0] != 0.0:
        raise ConfigError(f"--twist-schedule {path}: the first row must be at t = 0 s")
    return rows


@dataclass
class WalkRun:
    """The walks a schedule of commands runs one after the other, as one: one clock (each walk's
    planner counts its time from its own start), the steps landed over them all, and the plans
    walked (a change extends its walk's plan, a walk of another kind has its own)."""

    dt: float  # the control period, s
    plans: list[FootstepPlan]
    landings: int = 0
    _offset_s: float = 0.0
    _last_t: float = 0.0
    _double: bool | None = None  # the last cycle's support was double (None: no cycle yet)

    def clock(self, planner_t: float) -> float:
        """The run's time (s) of a setpoint at its planner's ``planner_t``."""
        if planner_t + self._offset_s < self._last_t - 1e-9:
            self._offset_s = self._last_t + self.dt - planner_t
        self._last_t = planner_t + self._offset_s
        return self._last_t

    def count(self, support: int) -> None:
        """One cycle's support (``footsteps.SUPPORT_*``): a landing where double follows single."""
        double = support == SUPPORT_DOUBLE
        if double and self._double is False:
            self.landings += 1
        self._double = double

    def walking(self, plan: FootstepPlan) -> int:
        """The index in ``plans`` of the plan a cycle walks (added when new)."""
        if plan is not self.plans[-1]:
            self.plans.append(plan)
        return len(self.plans) - 1


@dataclass
class TwistCommands:
    """A schedule of commands for one closed-loop walk of at most ``steps`` steps."""

    config: Config
    rows: list[tuple[float, Twist]]
    steps: int
    model: str
    notes: list[str] = field(default_factory=list)  # saturations and refusals, with their times
    applied: list[tuple[float, Twist]] = field(default_factory=list)  # (t, saturated command) in force
    _next: int = 0
    _in_place_since: float = 0.0  # when the turn in place under way was commanded, s

    def first_request(self) -> WalkRequest:
        """The walk of the first command (a still first command is refused: nothing to walk)."""
        request = self._request(0, 0)
        if request is None:
            raise RequestError("the first velocity command is zero: there is nothing to walk")
        return request

    def _request(self, index: int, steps_taken: int) -> WalkRequest | None:
        t, twist = self.rows[index]
        command, note = saturate(twist, self.config)
        if note:
            self.notes.append(f"t={t:g} s: {note}")
        self._next = index + 1
        self.applied.append((t, command))
        remaining = max(1, self.steps - steps_taken)
        return twist_request(command, self.config, remaining, self.model)

    def due(self, t: float) -> bool:
        return self._next < len(self.rows) and t >= self.rows[self._next][0] - 1e-9

    def apply(self, t: float, session: Any, steps_taken: int) -> None:
        """Hand the command due at ``t`` to ``session`` (a ``WalkSession``): a change from the next
        step; a still command, or one of another kind after a turn in place, closes the feet (a
        turn in place at the yaw its command asked for) and the next walk starts from there."""
        before = self.applied[-1] if self.applied else None
        request = self._request(self._next, steps_taken)
        live = session.planner.footsteps.request if session.walking else None
        try:
            action = command_action(live, request)
            if action != WALK and live is not None and live.in_place:
                wz = before[1].wz if before is not None else 0.0
                turned = wz * (t - self._in_place_since)
                session.close_feet("the turn in place ends", then=request, turned_rad=turned)
            elif action == CLOSE:
                session.close_feet("the velocity command is zero")
            else:
                session.request(request)
        except RequestError as exc:
            self.notes.append(f"t={t:g} s: refused: {exc}")
        if request is not None and request.in_place and (live is None or not live.in_place):
            self._in_place_since = t

    def command_at(self, t: float) -> list[float]:
        """The (saturated) command in force at ``t``: ``[vx, vy, wz]``."""
        current = [0.0, 0.0, 0.0]
        for start, twist in self.applied:
            if start <= t + 1e-9:
                current = twist.as_list()
        return current


def twist_tracking(
    t: np.ndarray, base_pos: np.ndarray, base_yaw: np.ndarray, support: list[str], commands: TwistCommands
) -> list[dict[str, Any]]:
    """Per command, the body-frame velocity the robot walked over its steady steps (ground truth).

    A command's steady steps start ``TRANSIENT_STEPS`` landings after its time and end at the last
    landing before the next command (or the walk's closing step); an even number of whole steps, so
    that the sway of the pelvis cancels. ``vx, vy`` are the pelvis velocity turned into the body
    frame (its yaw), averaged; ``wz`` is the yaw travelled over the time."""
    landings = [i for i in range(1, len(support)) if support[i] == "double" and support[i - 1] != "double"]
    out = []
    for j, (start, twist) in enumerate(commands.applied):
        end = commands.applied[j + 1][0] if j + 1 < len(commands.applied) else math.inf
        landed = [i for i in landings if start - 1e-9 <= t[i] < end]  # the command's landings
        inside = landed[:-1] if end == math.inf else landed  # the closing step is not steady walking
        inside = inside[TRANSIENT_STEPS:]
        if len(inside) % 2 == 0 and inside:
            inside = inside[:-1]
        entry: dict[str, Any] = {"t_start_s": float(start), "t_end_s": None, "cmd": twist.as_list()}
        entry["measured"] = None
        if len(inside) >= 3:
            a, b = inside[0], inside[-1]
            measured = _body_velocity(t, base_pos, base_yaw, a, b)
            entry.update(t_start_s=float(t[a]), t_end_s=float(t[b]), measured=measured)
        entry["steps_to_velocity"] = _steps_to_velocity(t, base_pos, base_yaw, landed, start, twist)
        out.append(entry)
    return out


def _steps_to_velocity(
    t: np.ndarray,
    base_pos: np.ndarray,
    base_yaw: np.ndarray,
    inside: list[int],
    start: float,
    twist: Twist,
) -> float | None:
    """How long, in steps of the command's duration, from a command (at ``start``) to the first two
    steps walked at its velocity (``within_tracking``, landing to landing, ground truth): the start
    of the first such window among the command's landings ``inside`` (before the next command).
    None when no window of the command is (a still command, one too short, or one never reached)."""
    if twist.still:
        return None
    step_s = float(np.median(np.diff(t[inside]))) if len(inside) >= 2 else 0.0
    for a, b in zip(inside, inside[2:], strict=False):
        if within_tracking(_body_velocity(t, base_pos, base_yaw, a, b), twist.as_list()):
            return (float(t[a]) - start) / step_s
    return None


def tracking_error(entry: dict[str, Any]) -> list[float] | None:
    """``measured - cmd`` of one ``twist_tracking`` entry (None when it was not measured)."""
    if entry["measured"] is None:
        return None
    return [m - c for m, c in zip(entry["measured"], entry["cmd"], strict=True)]


def plan_schedule(commands: TwistCommands) -> dict[str, Any]:
    """``irf-gait plan --twist-schedule``: the commands planned open loop (the walk session, as
    the closed loop and the planner node run it, without a robot), as ``plan.json``: per sample the
    loop's time, the COM, its velocity and the ZMP (world), the torso yaw, the support and the
    command in force; every foothold of every walk; per command the body-frame velocity planned
    over its steady steps (``twist_tracking`` of the planned COM and torso yaw)."""
    from irf_gait_ros.planning.session import WalkSession

    config = commands.config
    session = WalkSession(config)
    session.request(commands.first_request())
    run = WalkRun(config.mpc.control_period_s, [session.planner.footsteps])
    plans = run.plans
    rows: dict[str, list] = {k: [] for k in ("t", "com", "com_vel", "zmp", "yaw", "support", "twist_cmd")}
    walked_until = [0.0]  # each plan's last time walked (its own clock)
    while session.walking:
        cycle = session.cycle()
        out = cycle.output
        walked_until[-1] = max(walked_until[-1], out.t)
        t = run.clock(out.t)
        run.count(out.support)
        support = SUPPORT_NAMES[out.support]
        for name, value in (
            ("t", t), ("com", list(out.com)), ("com_vel", list(out.com_vel)), ("zmp", list(out.zmp)),
            ("yaw", cycle.yaw), ("support", support), ("twist_cmd", commands.command_at(t)),
        ):  # fmt: skip
            rows[name].append(value)
        if commands.due(t):
            commands.apply(t, session, run.landings)
        if session.planner is not None:
            run.walking(session.planner.footsteps)
            walked_until += [0.0] * (len(plans) - len(walked_until))
    t, com, yaw = np.array(rows["t"]), np.array(rows["com"]), np.array(rows["yaw"])
    tracking = twist_tracking(t, com, yaw, rows["support"], commands)
    robot = config.robot
    # The footholds stood on: each plan's up to its last cycle (a change keeps those before it).
    footholds = {
        (f.side, f.x, f.y, f.yaw)
        for fs, until in zip(plans, walked_until, strict=True)
        for f in fs.footholds
        if f.t_start <= until + 1e-9
    }
    return {
        "summary": {
            "model": commands.model,
            "steps": session.steps_done,
            "walks": len(plans),
            "twist_tracking": tracking,
            "twist_notes": list(commands.notes),
            "message": session.message,
        },
        "dt": config.mpc.control_period_s,
        **{k: np.round(np.asarray(v, float), 6).tolist() for k, v in rows.items() if k != "support"},
        "support": rows["support"],
        "footsteps": [
            {"side": side, "x": x, "y": y, "yaw": f_yaw} for side, x, y, f_yaw in sorted(footholds)
        ],
        "foot_size": [robot.foot_length_m, robot.foot_width_m],
    }

"""Velocity commands (a body-frame twist, as ``cmd_vel`` carries it) as walks of the IRF planner.

A constant twist ``(vx, vy, wz)`` (m/s forward, m/s to the left, rad/s counter-clockwise, body frame)
moves the body on a circle: the COM path's speed is ``v = |(vx, vy)|``, its curvature ``wz / v`` and
its tangent the velocity, which points ``atan2(vy, vx)`` (the walk angle) to the left of the body's
heading. The IRF is the frame of that path, whatever the body's heading, so a walk backward (walk
angle pi), sideways (+-pi/2) or diagonal is, in the IRF, the paper's straight or turning walk with
the feet placed about the body (``footsteps.irf_of``), and the centrifugal shift ``v^2 h / (g r)``
(Eq 7) takes the path's speed and curvature. With ``v -> 0`` at a finite ``wz`` the path shrinks to
a point (``r = v / |wz| -> 0``): the shift ``wz^2 r h / g`` goes to 0 and the IRF to a fixed frame at
that point, in which the feet turn about the COM: a turn in place, planned as that limit.

Each step lasts ``gait.step_duration_s``; the step advances the path by ``v T`` and turns the body
by ``wz T``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from irf_gait_ros.config import Config
from irf_gait_ros.errors import RequestError
from irf_gait_ros.planning.request import WalkRequest

# Below these a command's part is zero (m/s, rad/s): the walk stops rather than creep.
STILL_MPS = 1e-3
STILL_RADPS = 1e-3


@dataclass(frozen=True)
class Twist:
    """A body-frame velocity command: ``vx`` forward and ``vy`` leftward (m/s), ``wz`` yaw rate
    (rad/s, counter-clockwise)."""

    vx: float
    vy: float
    wz: float

    @classmethod
    def parse(cls, text: str) -> Twist:
        """``"VX,VY,WZ"`` as a twist, or RequestError with a one-line reason."""
        parts = text.split(",")
        if len(parts) != 3:
            raise RequestError(f"a twist is VX,VY,WZ (three numbers), got {text!r}")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise RequestError(f"a twist is VX,VY,WZ (three numbers), got {text!r}") from None
        return cls(*values)

    def checked(self) -> Twist:
        for name, value in (("vx", self.vx), ("vy", self.vy), ("wz", self.wz)):
            if not math.isfinite(value):
                raise RequestError(f"the velocity command's {name} is {value} (not finite)")
        return self

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx, self.vy)

    @property
    def still(self) -> bool:
        return self.speed_mps < STILL_MPS and abs(self.wz) < STILL_RADPS

    def as_list(self) -> list[float]:
        return [self.vx, self.vy, self.wz]


def saturate(twist: Twist, config: Config) -> tuple[Twist, str]:
    """``twist`` within ``gait.yaml``'s limits, and what was changed ("": nothing).

    Each axis is clipped to its limit; then a mix of axes is scaled down, direction kept, onto the
    ellipsoid through the limits (``(vx/vx_max)^2 + (vy/vy_max)^2 + (wz/wz_max)^2 <= 1``): each
    limit alone walks with room to spare, their corners do not (0.4 m/s backward with 0.2 m/s
    sideways and 0.3 rad/s had no MPC solution after five steps), and the ellipsoid's surface walks
    (docs/results.md, "Omnidirectional walking")."""
    gait = config.gait
    twist.checked()
    vx = min(max(twist.vx, -gait.max_backward_mps), gait.max_forward_mps)
    vy = min(max(twist.vy, -gait.max_lateral_mps), gait.max_lateral_mps)
    wz = min(max(twist.wz, -gait.max_yaw_rate_radps), gait.max_yaw_rate_radps)
    reach = math.sqrt(
        (vx / (gait.max_forward_mps if vx >= 0.0 else gait.max_backward_mps)) ** 2
        + (vy / gait.max_lateral_mps) ** 2
        + (wz / gait.max_yaw_rate_radps) ** 2
    )
    if reach > 1.0:
        vx, vy, wz = vx / reach, vy / reach, wz / reach
    notes = [
        f"{name} {asked:g} -> {got:.3g}"
        for name, asked, got in (("vx", twist.vx, vx), ("vy", twist.vy, vy), ("wz", twist.wz, wz))
        if got != asked
    ]
    return Twist(vx, vy, wz), ("saturated to the limits: " + ", ".join(notes)) if notes else ""


def twist_request(twist: Twist, config: Config, steps: int, model: str = "irf") -> WalkRequest | None:
    """The walk of a constant ``twist`` (already saturated) for ``steps`` steps; None when it is
    still (the walk stops). RequestError when it is not finite."""
    twist.checked()
    if twist.still:
        return None
    gait = config.gait
    period = gait.step_duration_s
    speed = twist.speed_mps
    if speed < STILL_MPS:
        # The r -> 0 limit: the path is a point, the body turns wz T per step about it.
        request = WalkRequest.from_defaults(gait, steps=steps, radius_m=math.inf, model=model)
        walk = {"turn_in_place_rad": twist.wz * period}
    else:
        radius = math.inf if abs(twist.wz) < STILL_RADPS else speed / abs(twist.wz)
        request = WalkRequest.from_defaults(
            gait,
            steps=steps,
            step_length_m=speed * period,
            radius_m=radius,
            direction="left" if twist.wz > 0 else "right",
            model=model,
        )
        walk = {"walk_angle_rad": math.atan2(twist.vy, twist.vx)}
    return dataclasses.replace(request, start_duration_s=gait.twist_start_duration_s, **walk)


# What a new velocity command does to the walk (``command_action``): the planner node's cmd_vel and
# the offline schedules (``tools/twist_walk.py``) both follow it, so the two cannot drift apart.
WALK, CLOSE, CLOSE_THEN_WALK = "walk", "close", "close then walk"


def command_action(live: WalkRequest | None, request: WalkRequest | None) -> str:
    """What the walk of ``request`` (None: a still command) does to the walk in progress ``live``
    (None: standing): ``CLOSE`` ends it with the feet together; ``CLOSE_THEN_WALK`` ends a turn in
    place at the yaw its command asked for, and the new walk (of another kind) starts from there;
    ``WALK`` starts the walk, or changes the one in progress (``WalkSession.request``: from its
    next step, or, for another kind, from where it closes its feet)."""
    from irf_gait_ros.planning.footsteps import same_kind

    if live is not None and live.in_place and (request is None or not same_kind(live, request)):
        return CLOSE if request is None else CLOSE_THEN_WALK
    return CLOSE if request is None else WALK

"""A walk request: what to walk (steps, step length and time, radius, direction, model).

It travels beside the configuration (how the robot is built and tuned), not inside it: footsteps,
planner and session each take the request for what to walk and the configuration for the rest.
``config/gait.yaml`` gives the defaults of a request; every field is validated with the same ranges
and messages as the YAML, a CLI flag or a ROS parameter.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from irf_gait_ros.config import GaitConfig, check_value, field_specs
from irf_gait_ros.errors import ConfigError

REQUEST_FIELDS = ("steps", "step_length_m", "step_duration_s", "radius_m", "direction", "model")


@dataclass(frozen=True)
class WalkRequest:
    """One walk: ``steps`` swing phases of ``step_length_m`` (COM arc, m) in ``step_duration_s`` (s)
    along a circle of COM radius ``radius_m`` (inf = straight) turning ``direction``, by ``model``."""

    steps: int
    step_length_m: float
    step_duration_s: float
    radius_m: float
    direction: str
    model: str
    # A path to walk (world waypoints, m; planning/paths.py) instead of one radius: the radius is
    # then the path's tightest, the direction its first turn's, for the checks and the reports.
    path: tuple[tuple[float, float], ...] | None = None
    # Omnidirectional walks (``from_twist``): the direction of travel in the body frame (rad, + to
    # the left: 0 forward, pi/2 sideways to the left, pi backward), so that the body heading is the
    # path heading minus it; and, for a turn in place (``step_length_m`` unused: the path is a
    # point), the body yaw per step (rad, + counter-clockwise).
    walk_angle_rad: float = 0.0
    turn_in_place_rad: float = 0.0
    # A turn in place that ends: the body's final yaw from the path heading (rad, + counter-clockwise),
    # which its last two steps reach (the velocity command integrated up to its stop), or None.
    in_place_end_rad: float | None = None
    # The double support of a walk from standing before its first lift-off (s), or None for
    # ``gait.start_duration_s``: a velocity command's walk starts sooner (``gait.twist_start_duration_s``).
    start_duration_s: float | None = None

    @classmethod
    def from_defaults(cls, gait: GaitConfig, **changes: Any) -> WalkRequest:
        """The request of ``gait.yaml``'s defaults with ``changes``, each validated like the YAML.

        A radius of 0 means straight (the contract: 0 or inf)."""
        values = {name: getattr(gait, name) for name in REQUEST_FIELDS}
        specs = field_specs(GaitConfig)
        for name, value in changes.items():
            if name not in REQUEST_FIELDS:
                raise ConfigError(f"gait: unknown setting {name}")
            if name == "radius_m" and value == 0.0:
                value = math.inf
            values[name] = check_value("gait", name, value, specs[name])
        return cls(**values)

    def replace(self, **changes: Any) -> WalkRequest:
        new = WalkRequest.from_defaults(self, **changes)  # type: ignore[arg-type]
        kept = ("path", "walk_angle_rad", "turn_in_place_rad", "in_place_end_rad", "start_duration_s")
        return dataclasses.replace(new, **{name: getattr(self, name) for name in kept})

    def start_s(self, gait: GaitConfig) -> float:
        """The double support before the first lift-off of this walk from standing (s)."""
        return gait.start_duration_s if self.start_duration_s is None else self.start_duration_s

    @property
    def in_place(self) -> bool:
        """A turn in place: the COM path is a point (the r -> 0 limit of a turn)."""
        return self.turn_in_place_rad != 0.0

    @property
    def sideways(self) -> bool:
        """The travel has a sideways part (the walk angle is not 0 or pi)."""
        return abs(math.sin(self.walk_angle_rad)) > 1e-9

    def along(self, waypoints: Any) -> WalkRequest:
        """This walk along the path through ``waypoints`` ((n, 2) world, m)."""
        return dataclasses.replace(self, path=tuple((float(x), float(y)) for x, y in waypoints))

    @property
    def curvature(self) -> float:
        """Signed path curvature in 1/m: positive for a left (counter-clockwise) turn, 0 when straight."""
        if math.isinf(self.radius_m):
            return 0.0
        return (1.0 if self.direction == "left" else -1.0) / self.radius_m

    @property
    def speed_mps(self) -> float:
        """Average COM speed along the path, m/s (0 in place)."""
        return 0.0 if self.in_place else self.step_length_m / self.step_duration_s

    @property
    def advance_m(self) -> float:
        """COM path length per step, m (0 in place)."""
        return 0.0 if self.in_place else self.step_length_m

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

"""Which feet are on the ground, from the ankle F/T normal force, with hysteresis and a handover.

A foot comes into contact when its normal force rises above ``on_n`` and leaves it when the force
falls below ``off_n`` (``off_n < on_n``): a foot that grazes the floor at touch-down, or unloads
slowly at lift-off, does not chatter between the two. In double support each foot in contact is
weighted by its share of the normal force, so the estimate hands over smoothly from one stance
foot to the other instead of jumping at a threshold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from irf_gait_ros.errors import ConfigError
from irf_gait_ros.robot.description import SIDES


@dataclass
class ContactDetector:
    on_n: float  # N: a foot above this is in contact
    off_n: float  # N: a foot in contact below this leaves it
    in_contact: dict[str, bool] = field(default_factory=lambda: {s: True for s in SIDES})

    def __post_init__(self) -> None:
        if not 0.0 <= self.off_n < self.on_n:
            raise ConfigError(f"contact thresholds need 0 <= off < on, got off {self.off_n}, on {self.on_n}")

    def update(self, normal_forces: dict[str, float]) -> dict[str, float]:
        """New contact states from the normal forces (N); returns each foot's weight (0..1, summing
        to 1 over the feet in contact, all 0 when none is)."""
        for side in SIDES:
            fz = normal_forces[side]
            threshold = self.off_n if self.in_contact[side] else self.on_n
            self.in_contact[side] = fz > threshold
        loads = {s: max(normal_forces[s], 0.0) if self.in_contact[s] else 0.0 for s in SIDES}
        total = sum(loads.values())
        return {s: load / total if total > 0.0 else 0.0 for s, load in loads.items()}

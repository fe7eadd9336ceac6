"""The disturbances a simulated walk can be given (``irf-gait sim --push-*``, ``--command-hold-*``,
``irf-gait push``): a push on the pelvis and a spell without new commands. Plain data and their
timing on a walk's plan; ``sim_run.ClosedLoop`` applies them. No simulator import, so the CLI can
name them without loading PyBullet."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.footsteps import FootstepPlan

FloatArray = NDArray[np.float64]

PUSH_DIRECTIONS = ("left", "right", "forward", "backward")
PUSH_PHASES = ("start", "middle", "end")  # of the single support: from lift-off, mid-way, up to touch-down


@dataclass(frozen=True)
class Push:
    """An evaluation push: ``impulse_ns`` (N s) as a constant force ``impulse / duration`` on the
    pelvis, ``direction`` in the robot's heading frame, in step ``step``'s single support (steps
    counted from 1): from its middle (the contract's), from its lift-off (``phase`` "start"), or
    ending at its touch-down ("end")."""

    impulse_ns: float
    direction: str = "left"
    step: int = 4
    duration_s: float = 0.1
    phase: str = "middle"

    def timing(self, footsteps: FootstepPlan) -> tuple[FloatArray, float]:
        """The force (N, world) and its start time (s) on this walk's plan."""
        if not 1 <= self.step <= len(footsteps.swings):
            raise IrfGaitError(f"--push-step must be within 1..{len(footsteps.swings)}, got {self.step}")
        if self.phase not in PUSH_PHASES:
            raise IrfGaitError(f"--push-phase takes {', '.join(PUSH_PHASES)}; got {self.phase!r}")
        swing = footsteps.swings[self.step - 1]
        t_start = {
            "start": swing.t_start,
            "middle": 0.5 * (swing.t_start + swing.t_end),
            "end": max(swing.t_end - self.duration_s, swing.t_start),
        }[self.phase]
        heading = float(footsteps.path.heading(footsteps.zmp_ref[footsteps.index(t_start), 1]))
        c, s = math.cos(heading), math.sin(heading)
        unit = {"forward": (c, s), "backward": (-c, -s), "left": (-s, c), "right": (s, -c)}[self.direction]
        force = self.impulse_ns / self.duration_s * np.array([unit[0], unit[1], 0.0])
        return force, t_start

    def as_dict(self, t_start: float) -> dict[str, float | int | str]:
        return {
            "impulse_ns": self.impulse_ns,
            "direction": self.direction,
            "step": self.step,
            "duration_s": self.duration_s,
            "phase": self.phase,
            "t_start_s": t_start,
        }


@dataclass(frozen=True)
class CommandHold:
    """No new command reaches the robot for ``duration_s`` from the walk's time ``at_s`` (s): a late
    or frozen controller. The robot plays the last command's preview (``preview``) or holds the
    last command; its estimator runs on; the controller then catches up on the missed periods in
    one cycle, as the planner node does on a late state."""

    at_s: float
    duration_s: float
    preview: bool = True

    def as_dict(self) -> dict[str, float | bool]:
        return {"at_s": self.at_s, "duration_s": self.duration_s, "preview": self.preview}

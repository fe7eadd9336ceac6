"""The planner's state machine between commands and control cycles (no ROS; the node wires it).

States follow ``PlannerStatus``: IDLE (standing), WALKING, DONE (the last walk ended), REJECTED (the
last command was refused; whatever was going on goes on), FAULT (the COM state stopped arriving:
motion stops, the planner stays up and walks again after the state returns and a new command).

Every request is validated before anything changes; a refused request leaves the walk in progress
(or the standstill) untouched. A command during a walk changes the gait from the next step on
(``replan_footsteps``) without stopping. Before a plan is accepted its first steps are planned
ahead open loop, so a speed the support polygon cannot carry is refused up front with the QP's reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config, with_gait
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.footsteps import FootstepPlan, plan_footsteps, replan_footsteps
from irf_gait_ros.planner import MODELS, CycleOutput, TurningWalkPlanner

FloatArray = NDArray[np.float64]

IDLE, WALKING, DONE, REJECTED, FAULT = 0, 1, 2, 3, 4
STATE_NAMES = {IDLE: "IDLE", WALKING: "WALKING", DONE: "DONE", REJECTED: "REJECTED", FAULT: "FAULT"}
MAX_MODEL_NAME = 16
# How far a new plan is run ahead open loop before it is accepted: a whole first step from a
# standstill; a quarter second for a change mid-walk (the control cycle waits meanwhile).
LOOKAHEAD_STEPS = 1
LOOKAHEAD_MIDWALK_S = 0.25


@dataclass(frozen=True)
class TurnRequest:
    """A walk as a TurnCommand asks for it (SI units; radius 0 or inf = straight)."""

    steps: int
    step_length: float
    step_duration: float
    radius: float
    direction: int
    model: str = ""


@dataclass
class SessionStep:
    """What one control cycle gives the node to publish."""

    walking: bool
    output: CycleOutput | None  # the setpoint while walking
    feet: dict[str, tuple[FloatArray, float]]  # side -> sole (xyz, yaw), world
    com: FloatArray  # (3,) COM target, world
    yaw: float  # torso yaw, rad
    message: str = ""  # fallback or completion notes


class RequestError(IrfGaitError):
    """A request that is refused before it changes anything."""


def validate(request: TurnRequest, config: Config) -> Config:
    """The request as a validated gait config, or RequestError with a one-line reason."""
    model = request.model or "irf"
    if len(model) > MAX_MODEL_NAME:
        raise RequestError(f"model name is {len(model)} characters long (at most {MAX_MODEL_NAME})")
    if model not in MODELS:
        raise RequestError(f"unknown model {model!r}: use one of {', '.join(MODELS)}")
    for name, value in (
        ("step_length", request.step_length),
        ("step_duration", request.step_duration),
        ("radius", request.radius),
    ):
        if isinstance(value, float) and math.isnan(value):
            raise RequestError(f"{name} is NaN")
    radius = request.radius
    if radius == 0.0 or (math.isinf(radius) and radius > 0):
        radius = math.inf
    if request.direction not in (-1, 1) and not math.isinf(radius):
        raise RequestError(f"direction must be +1 (left) or -1 (right), got {request.direction}")
    direction = "left" if request.direction == 1 else "right"
    try:
        return with_gait(
            config,
            steps=request.steps,
            step_length_m=request.step_length,
            step_duration_s=request.step_duration,
            radius_m=radius,
            direction=direction,
            model=model,
        )
    except IrfGaitError as exc:
        raise RequestError(str(exc).replace("gait.", "")) from None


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
        self._stand_feet = self._side_by_side(self._origin, self._heading)

    # ----- requests ---------------------------------------------------------------------------
    def request(self, request: TurnRequest) -> str:
        """Accept (start or change a walk) or raise RequestError; returns the status message."""
        if self.state == FAULT:
            raise RequestError(f"planner is in FAULT ({self.message}); waiting for the COM state")
        config = validate(request, self.config)
        walking = self.planner is not None and self.state == WALKING and not self.planner.done
        try:
            if walking:
                footsteps = replan_footsteps(self.planner.footsteps, self.planner.t, config)
            else:
                footsteps = plan_footsteps(config, tuple(self._origin), self._heading)
            planner = self._checked_planner(config, footsteps)
        except IrfGaitError as exc:
            raise RequestError(str(exc)) from None
        self.planner = planner
        self.state = WALKING
        g = config.gait
        radius = "straight" if math.isinf(g.radius_m) else f"r={g.radius_m:g} m {g.direction}"
        self.message = (
            f"{'changed' if walking else 'walking'}: {g.steps} steps of {g.step_length_m:g} m in "
            f"{g.step_duration_s:g} s, {radius}, model {g.model}"
        )
        return self.message

    def _checked_planner(self, config: Config, footsteps: FootstepPlan) -> TurningWalkPlanner:
        """A planner on ``footsteps`` continuing from the current state, checked a few steps ahead."""

        def fresh() -> TurningWalkPlanner:
            planner = TurningWalkPlanner(config, config.gait.model, footsteps)
            if self.planner is not None and self.state == WALKING and not self.planner.done:
                if planner.model == self.planner.model:
                    planner.state_irf = self.planner.state_irf.copy()
                    planner.state_world = self.planner.state_world.copy()
                else:
                    com, vel = self.planner.com_world()
                    planner.set_com(com, vel)
                planner.k = self.planner.k
            return planner

        probe = fresh()
        midwalk = self.planner is not None and self.state == WALKING
        ahead = (
            LOOKAHEAD_MIDWALK_S
            if midwalk
            else config.gait.start_duration_s + LOOKAHEAD_STEPS * config.gait.step_duration_s
        )
        horizon = probe.k + round(ahead / probe.dt)
        while not probe.done and probe.k < horizon:
            out = probe.cycle()
            if out.fallback:
                raise RequestError(f"the support polygon cannot carry this walk: {out.fallback}")
        return fresh()

    # ----- cycles -----------------------------------------------------------------------------
    def cycle(self) -> SessionStep:
        """One control period: the next setpoint while walking, the standing pose otherwise."""
        height = self.config.robot.com_height_m
        if self.state != WALKING or self.planner is None:
            return SessionStep(
                False, None, self._stand_feet, np.array([*self._origin, height]), self._heading
            )
        planner = self.planner
        out = planner.cycle()
        fs = planner.footsteps
        feet = {side: fs.foot_state(side, out.t) for side in ("left", "right")}
        self.steps_done = sum(1 for sw in fs.swings if sw.t_end <= out.t + 1e-9)
        message = out.fallback and f"MPC fallback to the previous solution: {out.fallback}"
        if planner.done:
            self._finish(fs)
        return SessionStep(True, out, feet, np.array([out.com[0], out.com[1], height]), out.alpha, message)

    def _finish(self, fs: FootstepPlan) -> None:
        last, partner = fs.footholds[-1], fs.footholds[-2]
        self._origin = 0.5 * (np.array([last.x, last.y]) + np.array([partner.x, partner.y]))
        self._heading = last.yaw
        self._stand_feet = self._side_by_side(self._origin, self._heading)
        self.state = DONE
        self.message = f"done: {self.steps_done} steps"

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
            fs, t = self.planner.footsteps, self.planner.t
            left, right = fs.foot_state("left", t), fs.foot_state("right", t)
            self._stand_feet = {
                "left": (left[0] * [1, 1, 0], left[1]),
                "right": (right[0] * [1, 1, 0], right[1]),
            }
            com, _ = self.planner.com_world()
            self._origin, self._heading = com, self.planner.heading()
        self.planner = None
        self.state = FAULT
        self.message = reason

    def recover(self) -> None:
        """The COM state is back: accept commands again (standing until one comes)."""
        if self.state == FAULT:
            self.state = IDLE
            self.message = "COM state is back; standing, waiting for a command"

    def measured_com(self, com: FloatArray, vel: FloatArray, gain: float) -> None:
        """Blend the measured COM state into the planner's (``gain`` 0: model only, 1: measurement)."""
        if gain <= 0.0 or self.planner is None or self.state != WALKING:
            return
        model_com, model_vel = self.planner.com_world()
        self.planner.set_com(
            model_com + gain * (com[:2] - model_com), model_vel + gain * (vel[:2] - model_vel)
        )

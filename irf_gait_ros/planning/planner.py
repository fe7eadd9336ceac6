"""The turning-walk planner: footsteps, AZR and MPC run cycle by cycle (the Sec. 4 algorithm).

Each 4 ms control cycle ``k`` (Sec. 4, "The general k-th iteration"):

1. The model (``planning/models.py``: ``irf``, ``lip``, ``world``) solves its QPs over the horizon.
   ``irf``: the forward (``y``) QP of the plain LIP; from its predicted forward speed the
   centrifugal shift of Eq 7 along the horizon; the lateral (``x``) QP with that shift.
2. Apply the first ZMP velocity for one control period, integrating the LIP exactly.
3. Map the COM, its velocity and the ZMP to the world (heading ``alpha`` from the IRF, Eqs 21-22
   in closed form, see ``irf_frame``).

The planner can run open loop (its own model is the plant, ``irf-gait plan``) or closed loop: every
cycle the COM state may be replaced by a measurement (the simulator, the ROS bridge) while the ZMP
state stays the planner's own. A failed QP mid-walk falls back to the previous solution, shifted
in time, and says so; beyond that solution's horizon it raises InfeasibleError.
"""

from __future__ import annotations

import bisect
import copy
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import InfeasibleError, InvalidRequestError
from irf_gait_ros.planning.footsteps import SUPPORT_NAMES, FootstepPlan, plan_footsteps
from irf_gait_ros.planning.lip import discretize
from irf_gait_ros.planning.models import MODELS, ModelSetup, PlanModel
from irf_gait_ros.planning.mpc import Horizon, MpcSolution, tail_weights
from irf_gait_ros.planning.request import WalkRequest

FloatArray = NDArray[np.float64]


class CycleOutput(NamedTuple):
    """The setpoint of one control cycle, for the time ``t`` (s) at its end.
    A named tuple, not a frozen dataclass: made every control cycle, where a frozen dataclass's
    per-field ``object.__setattr__`` costs a few microseconds; read-only all the same."""

    t: float
    com: FloatArray  # world (x, y), m
    com_vel: FloatArray  # world, m/s
    zmp: FloatArray  # world, m
    com_irf: FloatArray  # IRF (x, y), m
    com_vel_irf: FloatArray  # IRF, m/s
    zmp_irf: FloatArray  # IRF, m
    alpha: float  # COM heading, rad
    dzmp: float  # |Eq 7 shift| at the current forward speed, m
    support: int  # SUPPORT_DOUBLE / LEFT / RIGHT at t
    solve_s: float  # MPC solve time of this cycle (all QPs), s
    cycle_s: float  # everything the planner did this cycle, s
    fallback: str = ""  # why the previous solution was reused, when it was


@dataclass
class PlanLog:
    """Per-cycle arrays of a whole walk (open or closed loop)."""

    rows: list[CycleOutput] = field(default_factory=list)

    def array(self, name: str) -> FloatArray:
        return np.array([getattr(r, name) for r in self.rows])


def make_model(name: str, config: Config, footsteps: FootstepPlan) -> PlanModel:
    """The model ``name`` on ``footsteps``, or InvalidRequestError naming the known ones."""
    if name not in MODELS:
        raise InvalidRequestError(f"unknown model {name!r}: use one of {', '.join(MODELS)}")
    mpc, omega = config.mpc, config.robot.omega
    dt = mpc.control_period_s
    horizon = Horizon.build(dt, mpc.horizon_sample_s, mpc.horizon_samples)
    tail = tail_weights(omega, horizon.length_s, dt, round(mpc.tail_duration_s / dt))
    tail_start = int(horizon.control_steps[-1])
    setup = ModelSetup(config, footsteps, omega, dt, horizon, tail, discretize(omega, dt), tail_start)
    return MODELS[name](setup)


class TurningWalkPlanner:
    """One walk, as ``request`` asks (its footsteps and its model), with the robot of ``config``."""

    def __init__(self, config: Config, request: WalkRequest, footsteps: FootstepPlan | None = None) -> None:
        self.config, self.request = config, request
        self.footsteps = footsteps if footsteps is not None else plan_footsteps(request, config)
        self.impl = make_model(request.model, config, self.footsteps)
        self.model = self.impl.name
        setup = self.impl.setup
        self.omega, self.dt, self.horizon = setup.omega, setup.dt, setup.horizon
        self._sample_times = self.horizon.t.tolist()
        self.k = 0
        self.fallbacks = 0
        self.recaptured = 0  # solves whose DCM was moved to where the moved boxes hold it
        self.last_solution: tuple[int, list[MpcSolution]] | None = None  # (cycle, solutions)
        self._measured: tuple[FloatArray, FloatArray] | None = None

    # ----- state -------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.k * self.dt

    @property
    def done(self) -> bool:
        return self.k >= self.footsteps.samples - 1

    def com_world(self) -> tuple[FloatArray, FloatArray]:
        """The planner's own COM position and velocity (world, m and m/s)."""
        return self.impl.com_world()

    def heading(self) -> float:
        """COM heading alpha (rad) of the current state."""
        return float(self.footsteps.path.heading(self.impl.state_irf[1, 0]))

    def soles_at(self, k: int) -> dict[str, tuple[FloatArray, float]]:
        """Both soles (world centre (x, y, z) and yaw) at timeline sample ``k``: the planned ones,
        with the footholds moved while walking (``step_shift``)."""
        fs, shifts = self.footsteps, self.impl.shifts
        soles = {side: fs.foot_at(side, k) for side in ("left", "right")}
        if shifts:
            soles = {side: shifts.sole(side, k, sole) for side, sole in soles.items()}
        return soles

    def snapshot(self) -> TurningWalkPlanner:
        """This walk as it is now (cycle count, state, plan), apart from the planner that walks on:
        what a change planned beside the control cycle continues from (``WalkSession.plan``)."""
        twin = copy.copy(self)
        twin.impl = copy.copy(self.impl)
        twin.impl.state_irf = self.impl.state_irf.copy()
        twin.impl.state_world = self.impl.state_world.copy()
        return twin

    def continue_from(self, previous: TurningWalkPlanner) -> None:
        """Take over a walk in progress: its cycle count and state (its COM, for another model)."""
        if previous.model == self.model:
            self.impl.state_irf = previous.impl.state_irf.copy()
            self.impl.state_world = previous.impl.state_world.copy()
        else:
            self.reanchor_com(*previous.com_world())
        self.k = previous.k
        # The footholds it moved that this walk keeps (a change keeps the walk's footholds up to its
        # next step, in the same IRF: ``replan_footsteps``) stay moved.
        kept = self.footsteps.footholds
        for index, moved in previous.impl.shifts.moved.items():
            if index < len(kept) and kept[index] == previous.footsteps.footholds[index]:
                self.impl.shifts.carry(moved)

    def continue_across(self, previous: TurningWalkPlanner) -> None:
        """Take over, at the start of this walk's own timeline, the COM and ZMP of a walk on another
        path (a walk of another kind that starts as the previous one closes its feet): its state
        goes through the world into this walk's frame."""
        self.reanchor_com(*previous.com_world())
        self.impl.set_zmp_world(previous.impl.zmp_world())

    def measure_com(self, com_world: FloatArray, com_vel_world: FloatArray, gain: float) -> None:
        """Start the next cycle's MPC from the measured COM state (world, m and m/s), blended as
        ``model + gain (measured - model)``; the planner's own state is not overwritten.

        The QP's initial COM state is the (blended) measurement, so its first ZMP rate answers the
        robot's real deviation; that rate is then applied to the planner's own LIP state, whose COM
        the joint servos track. Overwriting the state instead would make the COM target follow the
        servo's lag, and no corrective ZMP would ever be executed.
        """
        model_com, model_vel = self.com_world()
        com = model_com + gain * (np.asarray(com_world, float)[:2] - model_com)
        vel = model_vel + gain * (np.asarray(com_vel_world, float)[:2] - model_vel)
        self._measured = _finite_com(com, vel) if gain > 0.0 else None

    def reanchor_com(self, com_world: FloatArray, com_vel_world: FloatArray) -> None:
        """Move the planner's own COM state to ``com_world``, ``com_vel_world`` (world, m and m/s),
        its ZMP kept: a walk taken over by another model or on another path, and the plan following
        the robot where a step adjustment takes the robot's error (``control/step_adjuster.py``)."""
        com, vel = _finite_com(com_world, com_vel_world)
        self.impl.state_irf, self.impl.state_world = self.impl.with_com(com, vel)

    def skip(self, samples: int) -> int:
        """Move the walk's timeline on by ``samples`` control periods without moving its state:
        what is left of the step under way is that much shorter, and every later step comes that
        much sooner (step-time adaptation: ``control/step_adjuster.py``). The COM state is in path
        coordinates (arc length, offset), which do not depend on the time, so it stands where it
        is, on the shortened timeline. Returns the periods skipped (not past the walk's end)."""
        n = max(0, min(int(samples), self.footsteps.samples - 1 - self.k))
        self.k += n
        return n

    def _solve_state(self) -> tuple[FloatArray, FloatArray]:
        """(IRF, world) states the QP starts from: the planner's own, or with the measured COM."""
        if self._measured is None:
            return self.impl.state_irf, self.impl.state_world
        measured, self._measured = self._measured, None
        return self.impl.with_com(*measured)

    def plan_ahead(
        self, horizon_s: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.intp]] | None:
        """The last solution at its horizon samples after now, up to the first at least
        ``horizon_s`` ahead: world COM, COM velocity, ZMP ((m, 2) each) and heading (m,)
        (``PlanModel.predicted_world``), and each sample's timeline index; None before the first
        solution."""
        if self.last_solution is None:
            return None
        k0, solutions = self.last_solution
        index = k0 + self.horizon.control_steps
        reach = int(np.searchsorted(index, self.k + horizon_s / self.dt - 1e-9)) + 1
        index = index[: min(reach, index.size)]
        com, velocity, zmp, heading = self.impl.predicted_world(solutions, index.size)
        ahead = index > self.k
        return com[ahead], velocity[ahead], zmp[ahead], heading[ahead], index[ahead]

    def predicted_com_world(self) -> FloatArray:
        """The last solution's predicted COM at the horizon samples (world, (N, 2), m); empty before."""
        if self.last_solution is None:
            return np.zeros((0, 2))
        return self.impl.predicted_com_world(self.last_solution[1])

    # ----- one cycle ---------------------------------------------------------------------------
    def _horizon_indices(self) -> tuple[NDArray[np.intp], int]:
        """The timeline index of each horizon sample, and of now (where the tail is counted from)."""
        n = self.footsteps.support.size
        return np.minimum(self.k + self.horizon.control_steps, n - 1), min(self.k, n - 1)

    @property
    def _can_recapture(self) -> bool:
        """A QP without a solution is solved again recaptured: footholds are moved, and the model
        can move its DCM to where their boxes hold it."""
        return bool(self.impl.shifts) and self.impl.recaptures

    def feasible(self, recapture: bool = False) -> str:
        """ "" when this cycle's QP has a solution from the current state, else the reason; the
        walk's state and cycle count are left as they are (a check before taking a new plan).
        ``recapture``: as ``cycle`` solves it, with the lateral DCM moved to where the boxes of
        moved footholds hold it."""
        state_irf, state_world = self.impl.state_irf, self.impl.state_world
        try:
            self.impl.solve(*self._horizon_indices(), state_irf, state_world)
        except InfeasibleError as exc:
            if not (recapture and self._can_recapture):
                return str(exc)
            kept = state_irf.copy()
            try:
                self.impl.solve(*self._horizon_indices(), kept.copy(), state_world.copy(), recapture=True)
            except InfeasibleError as again:
                return str(again)
            finally:  # the recapture moves the model's own state too
                self.impl.state_irf = kept
        return ""

    def cycle(self, periods: int = 1) -> CycleOutput:
        """Plan and apply ``periods`` control periods (one unless the robot's time moved on by
        more: states were missed); returns the setpoint at their end.

        One QP is solved, from the current state (with the measured COM, ``measure_com``), and its
        inputs are applied over all the periods, as the receding horizon would have applied the
        first of each: catching up costs one solve, so a late cycle does not make the next one later.
        """
        start = time.perf_counter()
        idx, now = self._horizon_indices()
        fallback = ""
        state = self._solve_state()
        try:
            try:
                solutions = self.impl.solve(idx, now, *state)
            except InfeasibleError:
                # Footholds moved by step adjustment: the plan's DCM moved to where its boxes hold it.
                if not self._can_recapture:
                    raise
                solutions = self.impl.solve(idx, now, *state, recapture=True)
                self.recaptured += 1
            self.last_solution = (self.k, solutions)
            solve_s = sum(s.solve_time_s for s in solutions)
        except InfeasibleError as exc:
            if self.last_solution is None:
                raise
            fallback, solve_s = str(exc), 0.0
            self.fallbacks += 1
        k0, solutions = self.last_solution
        for _ in range(max(int(periods), 1)):
            try:
                u = self._input_after(solutions, (self.k - k0) * self.dt)
            except InfeasibleError as exc:
                raise InfeasibleError(f"{fallback or exc}; the previous solution ran out") from exc
            self.impl.apply(u, self.k)
            self.k += 1
            if self.done:
                break
        return self._output(solve_s, start, fallback)

    def _input_after(self, solutions: list, elapsed_s: float) -> FloatArray:
        """The solution's ZMP rates for the moment ``elapsed_s`` after its start (s)."""
        j = bisect.bisect_right(self._sample_times, elapsed_s + 1e-12) - 1
        if j >= self.horizon.h.size:
            raise InfeasibleError(f"the solution covers {self.horizon.t[-1]:.3f} s, not {elapsed_s:.3f} s")
        return self.impl.input_at(solutions, j)

    def setpoint(self) -> CycleOutput:
        """The setpoint of the current state, without planning (the standstill before a walk)."""
        return self._output(0.0, time.perf_counter(), "")

    def _output(self, solve_s: float, start: float, fallback: str) -> CycleOutput:
        path, fs = self.footsteps.path, self.footsteps
        v = self.impl.view()
        if v.alpha is None or v.kappa is None:
            _, _, alpha, kappa = path.frame_at(float(v.com_irf[1]))
        else:
            alpha, kappa = v.alpha, v.kappa
        speed = float(v.com_vel_irf[1])
        dzmp = abs(speed * speed * kappa) / (self.omega * self.omega)  # |Eq 7|, m
        k = min(self.k, fs.support.size - 1)
        return CycleOutput(
            t=self.t,
            com=v.com,
            com_vel=v.com_vel,
            zmp=v.zmp,
            com_irf=v.com_irf,
            com_vel_irf=v.com_vel_irf,
            zmp_irf=v.zmp_irf,
            alpha=alpha,
            dzmp=dzmp,
            support=int(fs.support[k]),
            solve_s=solve_s,
            cycle_s=time.perf_counter() - start,
            fallback=fallback,
        )

    def run(self) -> PlanLog:
        """Open loop to the end of the walk; the first row is the initial standstill."""
        log = PlanLog()
        log.rows.append(self.setpoint())
        while not self.done:
            log.rows.append(self.cycle())
        return log


@dataclass(frozen=True)
class PlannerInTransit:
    """A walk as another process needs it to plan from it, or to walk it (the planning worker and
    its answer, ``planning/worker.py``): its plan (``FootstepPlan.in_transit``: the timeline from
    what planning from its present reads), its cycle count and state, and its moved footholds. The
    model is made again where it arrives (0.5-1 ms for ``irf``) instead of pickled (its per-sample
    arrays and QPs weigh as much as the whole plan): what ``continue_from`` takes of a walk, a
    planner ``restore`` makes has as well."""

    config: Config
    request: WalkRequest
    footsteps: FootstepPlan
    k: int
    fallbacks: int
    state_irf: FloatArray
    state_world: FloatArray
    moved: dict
    memory: object  # the model's linearization point (``PlanModel.memory``)

    @classmethod
    def of(cls, planner: TurningWalkPlanner, footsteps: FootstepPlan) -> PlannerInTransit:
        """``planner`` with ``footsteps``, its own plan in transit."""
        impl = planner.impl
        return cls(
            planner.config,
            planner.request,
            footsteps,
            planner.k,
            planner.fallbacks,
            impl.state_irf.copy(),
            impl.state_world.copy(),
            dict(impl.shifts.moved),
            impl.memory(),
        )

    def restore(self, walked: bool = True) -> TurningWalkPlanner:
        """The walk as a planner of this process; ``walked``: with what its first cycle makes
        made now (``PlanModel.prepare``), as a walk to be taken over by a control cycle is."""
        planner = TurningWalkPlanner(self.config, self.request, self.footsteps)
        planner.k, planner.fallbacks = self.k, self.fallbacks
        planner.impl.state_irf, planner.impl.state_world = self.state_irf.copy(), self.state_world.copy()
        planner.impl.shifts.moved.update(self.moved)
        planner.impl.recall(self.memory)
        if walked:
            planner.impl.prepare()
        return planner


def _finite_com(com: FloatArray, vel: FloatArray) -> tuple[FloatArray, FloatArray]:
    com, vel = np.asarray(com, float)[:2], np.asarray(vel, float)[:2]
    if not (np.all(np.isfinite(com)) and np.all(np.isfinite(vel))):
        raise InvalidRequestError("measured COM state is not finite")
    return com, vel


def support_names(log: PlanLog) -> list[str]:
    return [SUPPORT_NAMES[int(s)] for s in log.array("support")]

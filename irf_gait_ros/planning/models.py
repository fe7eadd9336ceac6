"""The planner models as strategies behind one interface: ``irf``, ``lip`` and ``world``.

Each model owns its state and its QPs; :class:`~irf_gait_ros.planning.planner.TurningWalkPlanner`
runs the Sec. 4 cycle with whichever it is given and never asks which one it has.

* :class:`LipModel`: the paper's "previous LIP": both IRF axes are plain LIPs (Eq 5), the turn is
  only bent onto the arc.
* :class:`IrfModel`: the paper's method: the lateral axis gets the centrifugal ZMP shift of
  Eqs 6-7, computed along the horizon from the forward plan's speed.
* :class:`IrfFullModel`: the IRF LIP with every inertial term of the rotating frame (the COM's own
  radius, the Coriolis term), linearized each cycle about the last solution.
* :class:`WorldModel`: the baseline: one coupled 2-D LIP in the world, its ZMP region the IRF's AZR
  laid in the world as a box turned to the path's heading.

States are ``(2, 3)`` arrays, rows lateral/forward (IRF) or X/Y (world), columns ``(c, cdot, p)``
in m, m/s, m.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.signal import fftconvolve

from irf_gait_ros.compiled import kernel
from irf_gait_ros.config import Config
from irf_gait_ros.planning.footsteps import FootstepPlan, timeline_zeros
from irf_gait_ros.planning.lip import LipTransition, centrifugal_shift
from irf_gait_ros.planning.momentum import MomentumShift, leg_momentum_shift
from irf_gait_ros.planning.mpc import AxisMpc, Horizon, MpcSolution, Weights, WorldMpc
from irf_gait_ros.planning.step_shift import FootholdShifts

FloatArray = NDArray[np.float64]
_BOX_ROWS = 2  # two-sided rows per sample: along and across the heading


@dataclass(frozen=True)
class ModelSetup:
    """What every model is built from: the walk, the horizon and the MPC settings."""

    config: Config
    footsteps: FootstepPlan
    omega: float  # LIP natural frequency, 1/s
    dt: float  # control period, s
    horizon: Horizon
    tail_weights: FloatArray  # Eq 14's anticipative tail, per control period past the horizon
    advance: LipTransition  # exact LIP integration over one control period
    tail_start: int  # control periods from now to the tail's first (the horizon's end)

    @property
    def weights(self) -> Weights:
        mpc = self.config.mpc
        return Weights(mpc.weight_com_velocity, mpc.weight_zmp_velocity, mpc.weight_zmp_reference)


class StateView(NamedTuple):
    """The model's state in both frames (IRF rows lateral/forward; world X/Y), m and m/s.
    A named tuple, not a frozen dataclass: made every control cycle, where a frozen dataclass's
    per-field ``object.__setattr__`` costs a few microseconds; read-only all the same."""

    com_irf: FloatArray
    com_vel_irf: FloatArray
    zmp_irf: FloatArray
    com: FloatArray
    com_vel: FloatArray
    zmp: FloatArray
    # The path's heading (rad) and curvature (1/m) at the COM's arc length, when the view has them.
    alpha: float | None = None
    kappa: float | None = None


@kernel("b1(f8[:, ::1], i8[::1], i8[::1], f8[::1], f8[:, ::1])")
def _interval_means(
    sums: FloatArray,
    ends: NDArray[np.intp],
    periods: NDArray[np.intp],
    per_period: FloatArray,
    out: FloatArray,
) -> bool:
    """``PlanModel.momentum_over`` where no sample is clipped (the horizon's samples ``ends`` all on
    the timeline, the first past its start): each interval's mean of the timeline whose running
    sums are ``sums`` (n + 1, 2), into ``out`` (N, 2). False (``out`` untouched) otherwise."""
    n = ends.size
    if ends[0] < periods[0] or ends[n - 1] >= sums.shape[0]:
        return False
    for j in range(1, n):
        if ends[j] - ends[j - 1] != periods[j]:
            return False
    for j in range(n):
        for a in range(2):
            out[j, a] = (sums[ends[j], a] - sums[ends[j] - periods[j], a]) * per_period[j]
    return True


class PlanModel(ABC):
    """One planner model: its state, its solve over the horizon and its one-period integration."""

    name: str
    recaptures = False  # its solve can move a DCM its boxes cannot hold to where they do

    def __init__(self, setup: ModelSetup) -> None:
        self.setup = setup
        self.footsteps = setup.footsteps
        self.path = setup.footsteps.path
        self._solvers: object = None
        self.state_irf = np.zeros((2, 3))
        start = self.path.to_world(0.0, 0.0)
        self.state_world = np.zeros((2, 3))
        self.state_world[:, 0] = start
        self.state_world[:, 2] = start
        # The legs' angular momentum as a known ZMP shift (momentum.py), when the config asks for it.
        if setup.config.mpc.leg_momentum:
            self.momentum = leg_momentum_shift(setup.footsteps, setup.config)
        else:
            self.momentum = MomentumShift.none(setup.footsteps.support.size)
        # Footholds moved while walking (step adjustment): the AZR moves with them.
        self.shifts = FootholdShifts(setup.footsteps, setup.tail_weights, setup.tail_start)

        steps = setup.horizon.control_steps
        self._interval_periods = np.diff(np.concatenate([[0], steps])).astype(np.intp)  # periods per interval
        self._per_period = 1.0 / self._interval_periods
        # Prefix sums from the first sample the plan holds (``FootstepPlan._rows_from``: a plan that
        # came from another process holds its timeline from what planning from its present reads).
        first = self.footsteps._rows_from
        self._momentum_sums = {}
        for frame, values in (("irf", self.momentum.irf), ("world", self.momentum.world)):
            sums = timeline_zeros((values.shape[0] + 1, 2))
            np.cumsum(values[first:], axis=0, out=sums[first + 1 :])
            self._momentum_sums[frame] = sums

    def momentum_over(self, idx: NDArray[np.intp], frame: str) -> FloatArray:
        """The legs' shift averaged over each horizon interval (N, 2): it changes within the 40 ms
        intervals (touch-down, lift-off), and the interval's mean is what the pendulum integrates.
        Interval j runs over the control periods from sample j-1 (the first: one period from now)
        to sample j; past the end of the timeline the last value holds."""
        sums, values = self._momentum_sums[frame], getattr(self.momentum, frame)
        ends = np.ascontiguousarray(idx, np.intp)
        out = np.empty((ends.size, 2))
        if _interval_means(sums, ends, self._interval_periods, self._per_period, out):
            return out  # no sample clipped: the common case
        starts = np.concatenate([[max(int(ends[0]) - 1, 0)], ends[:-1]])
        count = (ends - starts)[:, None]
        mean = (sums[ends] - sums[starts]) / np.maximum(count, 1)
        return np.where(count > 0, mean, values[starts])

    # ----- the QPs -----------------------------------------------------------------------------
    # Which QPs a model solves with: the IRF axes' (lip, irf, irf_full alike) or the world's.
    solver_family = ""

    @property
    def solvers(self) -> object:
        """This model's QPs, built at their first use (``_build_solvers``) unless taken from the
        walk this one continues (``take_solvers``)."""
        if self._solvers is None:
            self._solvers = self._build_solvers()
        return self._solvers

    @abstractmethod
    def _build_solvers(self) -> object:
        """The QPs, built and factorized (0.15-0.2 ms an axis), their first solve cold."""

    def solver_key(self) -> tuple:
        """What this model's QPs are made of (their family, omega and the MPC settings: sizes,
        weights, tolerances): two models of one key solve the same QPs."""
        return (self.solver_family, self.setup.omega, self.setup.config.mpc)

    def take_solvers(self, other: PlanModel) -> bool:
        """Solve with ``other``'s QPs, warm from its last solution: a change of the walk takes over
        the QPs of the walk it continues instead of building its own and solving its first cycle
        cold (0.7 ms of the planner node's process, measured: ``scripts/change_cost.py``). The QPs
        hold nothing of a walk but their last solution (every solve sets all its vectors), and
        both walks are solved in one thread, the control cycle's. False (nothing taken) when
        ``other`` has none built or they are of another make."""
        if other._solvers is None or other.solver_key() != self.solver_key():
            return False
        self._solvers = other._solvers
        return True

    def memory(self) -> object:
        """What the model keeps from one cycle for the next (None: nothing; ``irf_full`` its
        linearization point), for a copy of this walk made elsewhere (``PlannerInTransit``) to
        plan where this one would."""
        return None

    def recall(self, memory: object) -> None:
        """Take ``memory`` (another model's of the same walk: ``memory``); nothing here."""
        return None

    def prepare(self) -> None:
        """Make now what the first cycle would (the tail integrals, the timeline's rows): a walk
        made beside the control cycle (``PlannerInTransit``) does not slow that cycle down."""
        self._tails()

    @abstractmethod
    def _tails(self) -> FloatArray:
        """Per cycle of the timeline, the tail integrals of (lateral, forward) or (X, Y) (n, 2),
        made once."""

    def held_tail_integrals(self, values: FloatArray) -> FloatArray:
        """``tail_integrals`` of the rows the plan holds (``FootstepPlan._rows_from`` on), zeros
        before them (nobody reads them)."""
        first = self.footsteps._rows_from
        if first == 0:
            return self.tail_integrals(values)
        out = timeline_zeros(np.shape(values))
        out[first:] = self.tail_integrals(np.asarray(values)[first:])
        return out

    def tail_integrals(self, values: FloatArray) -> FloatArray:
        """Eq 14's anticipative tail of ``values`` (timeline, (n,) or (n, 2)) for every cycle ``k``
        of the timeline: ``sum_i w_i values[min(k + tail_start + i, n - 1)]`` with the tail weights
        ``w`` (``mpc.tail_weights``), past the timeline's end its last value held. Computed once per
        walk for all cycles (one FFT convolution per column) instead of a 1,000-sample dot product
        each cycle."""
        v = np.asarray(values, float)
        w = self.setup.tail_weights
        start, n = self.setup.tail_start, v.shape[0]
        pad = np.repeat(v[-1:], start + w.size, axis=0)
        window = np.concatenate([v, pad])[start : start + n + w.size - 1]
        if v.ndim == 1:
            return fftconvolve(window, w[::-1], mode="valid")[:n]
        return np.stack([fftconvolve(window[:, a], w[::-1], mode="valid")[:n] for a in range(v.shape[1])], 1)

    @abstractmethod
    def solve(
        self, idx: NDArray[np.intp], k: int, state_irf: FloatArray, state_world: FloatArray
    ) -> list[MpcSolution]:
        """The QP(s) over the horizon from the given state; ``idx`` the timeline index of each
        horizon sample, ``k`` that of now (the anticipative tail starts ``tail_start`` later)."""

    @abstractmethod
    def input_at(self, solutions: list[MpcSolution], j: int) -> FloatArray:
        """The ZMP velocity of horizon interval ``j`` (m/s)."""

    @abstractmethod
    def apply(self, u: FloatArray, k: int) -> None:
        """Integrate the LIP exactly over control period ``k`` (timeline index) with ZMP velocity ``u``."""

    @abstractmethod
    def view(self) -> StateView:
        """The state in both frames."""

    @abstractmethod
    def with_com(self, com_world: FloatArray, com_vel_world: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Copies of the (IRF, world) states with the COM position and velocity (world) replaced."""

    @abstractmethod
    def zmp_world(self) -> FloatArray:
        """The current ZMP of the state, world (x, y), m."""

    @abstractmethod
    def set_zmp_world(self, zmp_world: FloatArray) -> None:
        """Put the state's ZMP at ``zmp_world`` (world, m)."""

    @abstractmethod
    def predicted_com_world(self, solutions: list[MpcSolution]) -> FloatArray:
        """The COM the solution predicts at the horizon samples, world (N, 2), m."""

    @abstractmethod
    def predicted_world(
        self, solutions: list[MpcSolution], samples: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The solution's COM, COM velocity and ZMP at its first ``samples`` horizon samples (world,
        (samples, 2) each; m, m/s, m) and the COM heading there (rad): the plan ahead, for the
        command preview."""

    def com_world(self) -> tuple[FloatArray, FloatArray]:
        """The model's own COM position and velocity (world, m and m/s)."""
        v = self.view()
        return v.com, v.com_vel


class _IrfAxesModel(PlanModel):
    """Two decoupled IRF axes, each a 1-D box-constrained QP; subclasses give the lateral drift."""

    recaptures = True  # ``solve(..., recapture=True)``

    solver_family = "irf_axes"

    def __init__(self, setup: ModelSetup) -> None:
        super().__init__(setup)
        self._tail_values: FloatArray | None = None
        self._timeline: FloatArray | None = None
        self._no_velocity = np.zeros(setup.horizon.h.size)

    @property
    def axes(self) -> list[AxisMpc]:
        """The (lateral, forward) axes' QPs."""
        return self.solvers

    def _build_solvers(self) -> list[AxisMpc]:
        setup, mpc = self.setup, self.setup.config.mpc
        return [
            AxisMpc(setup.omega, setup.horizon, setup.weights, mpc.solver_eps_abs, mpc.solver_max_iter, name)
            for name in ("lateral", "forward")
        ]

    @abstractmethod
    def lateral_drift(self, forward_state: FloatArray, forward: MpcSolution | None) -> FloatArray:
        """The lateral ZMP shift ``d`` (m) per horizon interval (``forward`` given) or now (None)."""

    @abstractmethod
    def tail_drift(self) -> FloatArray:
        """The lateral shift over the timeline (n,) for the anticipative tail (m), at the reference
        speed."""

    def lateral_shift(
        self, state_irf: FloatArray, forward: MpcSolution, legs_irf: FloatArray, legs_world: FloatArray
    ) -> FloatArray:
        """The lateral ZMP shift (m) per horizon interval, beside the legs' ``legs_irf`` (N, 2) that
        the QP carries (their world form ``legs_world``): Eq 6's ``lateral_drift`` by default."""
        return self.lateral_drift(state_irf[1], forward)

    def forward_drift(
        self, state_irf: FloatArray, legs_irf: FloatArray, legs_world: FloatArray
    ) -> FloatArray | None:
        """The forward ZMP shift (m) per horizon interval beside the legs': none in Eq 6 (None)."""
        return None

    def drift_now(self, state_irf: FloatArray, legs_irf: FloatArray, legs_world: FloatArray) -> FloatArray:
        """Both axes' shifts (m) over the control period being applied, beside the legs' (2,)."""
        return np.array([float(self.lateral_drift(state_irf[1], None)), 0.0])

    def remember(self, solutions: list[MpcSolution], state_irf: FloatArray) -> None:
        """The cycle's solution, for models that linearize about it (nothing to keep in Eq 6)."""

    # Whether the shifts need the legs' shift in the world (irf_full bends it into the IRF).
    uses_world_legs = False

    def prepare(self) -> None:
        super().prepare()
        self._timeline_rows(np.zeros(1, np.intp))

    def _tails(self) -> FloatArray:
        """Per cycle of the timeline, the tail integrals of (lateral, forward) (n, 2), made once."""
        if self._tail_values is None:
            # Made once per plan: a plan from the planning worker comes with them, and the values
            # over the whole timeline (a walk's age long) are not made again for nothing.
            key = ("tails", self.name, self.setup.config)
            self._tail_values = self.footsteps.made_once(key, self._make_tails)
        return self._tail_values

    def _make_tails(self) -> FloatArray:
        fs, legs = self.footsteps, self.momentum.irf
        lateral = fs.zmp_ref[:, 0] + self.tail_drift() + legs[:, 0]
        return self.held_tail_integrals(np.stack([lateral, fs.zmp_ref[:, 1] + legs[:, 1]], 1))

    def _timeline_rows(self, idx: NDArray[np.intp]) -> FloatArray:
        """The plan's reference ZMP, box corners and reference velocity at the timeline indices
        ``idx``: (N, 8) rows ``[ref x, y, lo x, y, hi x, y, vel x, y]`` (one gather, not four)."""
        if self._timeline is None:  # from the first row the plan holds (``_rows_from``)
            fs, first = self.footsteps, self.footsteps._rows_from
            self._timeline = timeline_zeros((fs.support.size, 8))
            held = [a[first:] for a in (fs.zmp_ref, fs.zmp_lo, fs.zmp_hi, fs.vel_ref)]
            np.concatenate(held, axis=1, out=self._timeline[first:])
        return self._timeline[idx]

    def solve(
        self,
        idx: NDArray[np.intp],
        k: int,
        state_irf: FloatArray,
        state_world: FloatArray,
        recapture: bool = False,
    ) -> list[MpcSolution]:
        """``recapture``: a lateral DCM Eq 14 has no solution for is first moved to where it has one
        (``AxisMpc.capture_gap``), through its COM velocity, in ``state_irf`` and in this model's
        own state: a step adjustment's moved boxes, and the centrifugal shift of a plan it slowed
        (Eq 7), which the plan's lateral DCM does not follow. The forward DCM is the step
        adjuster's to move (``StepAdjuster._hold_plan``, by Eq 14's weight of the move): moved
        to the middle of its range here, the r 0.67 m turn's push forward survived 37.5 N s
        against >= 60 (one bisection each)."""
        (lateral, forward), tail = self.axes, self._tails()[k]
        sy = state_irf[1]
        over = self.momentum_over(idx, "irf")
        over_world = self.momentum_over(idx, "world") if self.uses_world_legs else over
        rows = self._timeline_rows(idx)
        ref, lo, hi, vel_ref = rows[:, 0:2], rows[:, 2:4], rows[:, 4:6], rows[:, 7]
        if self.shifts:
            move, tail_move = self.shifts.box_offsets(idx, k)
            ref, lo, hi, tail = ref + move, lo + move, hi + move, tail + tail_move
        drift = self.forward_drift(state_irf, over, over_world)
        sol_y = forward.solve(
            sy,
            over[:, 1] if drift is None else over[:, 1] + drift,
            vel_ref,
            ref[:, 1],
            lo[:, 1],
            hi[:, 1],
            float(tail[1]),
        )
        shift_x = self.lateral_shift(state_irf, sol_y, over, over_world) + over[:, 0]
        if recapture:
            self._recapture(
                state_irf, 0, lateral.capture_gap(state_irf[0], shift_x, lo[:, 0], hi[:, 0], float(tail[0]))
            )
        sol_x = lateral.solve(
            state_irf[0],
            shift_x,
            self._no_velocity,
            ref[:, 0],
            lo[:, 0],
            hi[:, 0],
            float(tail[0]),
        )
        self.remember([sol_x, sol_y], state_irf)
        return [sol_x, sol_y]

    def _recapture(self, state_irf: FloatArray, axis: int, gap_m: float) -> None:
        """Move axis ``axis``'s DCM by ``gap_m`` (m) through its COM velocity, in ``state_irf`` and in
        the model's own state if that is another array."""
        if gap_m == 0.0:
            return
        for state in {id(s): s for s in (state_irf, self.state_irf)}.values():
            state[axis, 1] += self.setup.omega * gap_m

    def input_at(self, solutions: list[MpcSolution], j: int) -> FloatArray:
        return np.array([s.u[j] for s in solutions])

    def apply(self, u: FloatArray, k: int) -> None:
        k = min(k, self.momentum.irf.shape[0] - 1)
        legs = self.momentum.irf[k]
        shift = self.drift_now(self.state_irf, legs, self.momentum.world[k]) + legs
        # Both axes at once: rows are (lateral, forward) states (c, cdot, p).
        self.state_irf = self.setup.advance.advance_rows(self.state_irf, np.asarray(u, float), shift)

    def view(self) -> StateView:
        rows, alpha, kappa = self.path.irf_state_to_world(self.state_irf)
        return StateView(*rows, alpha, kappa)

    def with_com(self, com_world: FloatArray, com_vel_world: FloatArray) -> tuple[FloatArray, FloatArray]:
        state_irf = self.state_irf.copy()
        xy = self.path.to_irf(com_world, state_irf[1, 0])
        state_irf[:, 0], state_irf[:, 1] = xy, self.path.velocity_to_irf(xy[0], xy[1], com_vel_world)
        return state_irf, self.state_world.copy()

    def zmp_world(self) -> FloatArray:
        return self.path.to_world(float(self.state_irf[0, 2]), float(self.state_irf[1, 2]))

    def set_zmp_world(self, zmp_world: FloatArray) -> None:
        self.state_irf[:, 2] = self.path.to_irf(np.asarray(zmp_world, float), self.state_irf[1, 0])

    def predicted_com_world(self, solutions: list[MpcSolution]) -> FloatArray:
        lateral, forward = solutions
        return self.path.to_world(lateral.com, forward.com)

    def predicted_world(
        self, solutions: list[MpcSolution], samples: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        (lateral, forward), path, n = solutions, self.path, samples
        x, y = lateral.com[:n], forward.com[:n]
        velocity = path.velocity_to_world(x, y, lateral.com_vel[:n], forward.com_vel[:n])
        return path.to_world(x, y), velocity, path.to_world(lateral.zmp[:n], forward.zmp[:n]), path.heading(y)


class LipModel(_IrfAxesModel):
    """The paper's "previous LIP": Eq 5 on both IRF axes, no centrifugal shift."""

    name = "lip"

    def lateral_drift(self, forward_state: FloatArray, forward: MpcSolution | None) -> FloatArray:
        return np.zeros(self.setup.horizon.h.size) if forward is not None else np.zeros(())

    def tail_drift(self) -> FloatArray:
        return np.zeros(self.footsteps.support.size)


class IrfModel(_IrfAxesModel):
    """The paper's method: the lateral LIP with Eq 7's centrifugal shift ``v^2 kappa / omega^2`` (m)."""

    name = "irf"

    @functools.cached_property
    def shift_ref(self) -> FloatArray:
        """Eq 7's shift (m) along the plan at the reference speed, for the anticipative tail: made
        when the tail is (``_tails``), not with every planner of a plan that already has it."""
        fs = self.footsteps
        return centrifugal_shift(fs.vel_ref[:, 1], fs.kappa_ref, self.setup.omega)

    def lateral_drift(self, forward_state: FloatArray, forward: MpcSolution | None) -> FloatArray:
        omega, kappa = self.setup.omega, self.path.kappa
        if forward is None:  # now: the current forward speed and curvature (scalars: the hot path)
            y, speed = forward_state[:2].tolist()
            return np.float64(-speed * speed * float(kappa(y)) / (omega * omega))  # Eq 7
        # Eq 7 along the horizon from the forward plan: speed and curvature at each interval start.
        speed = np.concatenate([forward_state[1:2], forward.com_vel[:-1]])
        if self.path.kappas.size == 1:  # one arc: one curvature (the common case, no look-up)
            return speed * speed * (-float(self.path.kappas[0]) / (omega * omega))
        where = np.concatenate([forward_state[:1], forward.com[:-1]])
        return centrifugal_shift(speed, kappa(where), omega)

    def tail_drift(self) -> FloatArray:
        return self.shift_ref


@kernel("void(f8[:, :], f8[:, :], f8[:, :], f8[:, :], f8[:], f8[:], f8[:], f8, f8[:, ::1])")
def _full_shifts(
    lateral: FloatArray, forward: FloatArray, legs_irf: FloatArray, legs_world: FloatArray,
    starts: FloatArray, kappas: FloatArray, seg_heading: FloatArray, omega2: float, out: FloatArray,
) -> None:  # fmt: skip
    """``IrfFullModel._shifts`` per row ``j`` of the (c, cdot, p) rows of both axes (N, 3) and the
    legs' shift (N, 2, IRF carried and world), into ``out`` (N, 2) = ``(d_x, d_y)``, m: the
    docstring's terms with the legs' shift as the IRF sees it at the pendulum's ZMP, minus the legs'
    shift the QPs already carry.

    The legs' shift (world, ``momentum.py``) as the IRF sees it: the world point ZMP + shift in IRF
    coordinates, minus the ZMP's (the frame bends it). Exact on a piece of constant curvature,
    where the IRF is polar about the turn centre: with the ZMP at signed radius
    ``rho = 1 / kappa + x_z`` and the shift ``(d_r, d_t)`` along ``e_r`` and the heading there, the
    shifted point is at radius ``sqrt((rho + d_r)^2 + d_t^2)`` and turned by
    ``atan2(d_t, rho + d_r)`` (signs as ``rho``'s), i.e. ``1 / kappa`` times that in arc length;
    straight, the shift is the IRF's as it is."""
    last = starts.size - 1
    for j in range(lateral.shape[0]):
        x, xdot, x_p = lateral[j, 0], lateral[j, 1], lateral[j, 2]
        y, ydot, y_p = forward[j, 0], forward[j, 1], forward[j, 2]
        i = min(max(int(np.searchsorted(starts, y, side="right")) - 1, 0), last)
        kappa = kappas[i]
        i = min(max(int(np.searchsorted(starts, y_p, side="right")) - 1, 0), last)
        kappa_z = kappas[i]
        alpha = seg_heading[i] + kappa_z * (y_p - starts[i])
        ca, sa = math.cos(alpha), math.sin(alpha)
        d_r = legs_world[j, 0] * sa - legs_world[j, 1] * ca
        d_t = legs_world[j, 0] * ca + legs_world[j, 1] * sa
        if abs(kappa_z) > 1e-9:
            rho = 1.0 / kappa_z + x_p
            sign = 1.0 if rho > 0.0 else (-1.0 if rho < 0.0 else 0.0)
            dx = sign * math.hypot(rho + d_r, d_t) - rho
            dy = math.atan2(sign * d_t, sign * (rho + d_r)) / kappa_z
        else:
            dx, dy = d_r, d_t
        x_z, y_z = x_p + dx, y_p + dy  # the pendulum point
        radius = 1.0 + kappa * x
        d_x = -kappa * (ydot * ydot) * radius / omega2 - 0.5 * kappa * (1.0 + kappa * x_z) * (
            (y - y_z) * (y - y_z)
        )
        d_y = 2.0 * kappa * xdot * ydot / (radius * omega2)
        d_y = d_y + kappa * (x - x_z) * (y - y_z) / radius
        out[j, 0] = d_x + dx - legs_irf[j, 0]
        out[j, 1] = d_y + dy - legs_irf[j, 1]


@kernel("void(f8[:], f8[:], f8[:], f8[:], f8[:, ::1])")
def _state_then_samples(
    state: FloatArray, com: FloatArray, com_vel: FloatArray, zmp: FloatArray, out: FloatArray
) -> None:
    """One axis' (c, cdot, p) rows: ``state`` then the samples ``(com, com_vel, zmp)[j]``, into
    ``out`` (rows 0..len(out) - 1)."""
    out[0] = state
    for j in range(out.shape[0] - 1):
        out[j + 1, 0], out[j + 1, 1], out[j + 1, 2] = com[j], com_vel[j], zmp[j]


@kernel("void(f8[:, ::1], i8[::1], f8[::1], f8[:, ::1])")
def _blend_rows(rows: FloatArray, below: NDArray[np.intp], weight: FloatArray, out: FloatArray) -> None:
    """``rows[i] + w (rows[i + 1] - rows[i])`` for each ``(i, w)`` of ``below``, ``weight``, into ``out``."""
    for j in range(below.size):
        i, w = below[j], weight[j]
        for c in range(rows.shape[1]):
            out[j, c] = rows[i, c] + w * (rows[i + 1, c] - rows[i, c])


class IrfFullModel(IrfModel):
    """The IRF LIP with every inertial term of the rotating frame (Sec. 4's exact kinematics).

    With ``x`` lateral (right), ``y`` the arc length and ``kappa`` the path curvature (> 0 turning
    left), the IRF of Eqs 21-22 is a polar frame about the turn centre: a point is at radius
    ``r = (1 + kappa x) / |kappa|`` and angle ``theta = kappa y`` (its world velocity is
    ``ydot (1 + kappa x) t + xdot e_r``). The point-mass LIP of the world, ``zmp = com - a /
    omega^2`` (``omega^2 = g / h``), with the COM's acceleration in that frame (method notes, "The full
    rotating-frame terms", with ``n = -x``)

        a_r = xddot - kappa ydot^2 (1 + kappa x),   a_t = (1 + kappa x) yddot + 2 kappa xdot ydot

    and the ZMP's polar coordinates taken exactly to second order in the COM-ZMP offset (its
    tangential offset is ``(1 + kappa x_z)(y - y_z)`` at the ZMP's radius, and that offset lifts the
    ZMP's radius by its square over twice the radius), gives, per axis, the LIP with a ZMP shift
    (``lip.py``: ``cddot = omega^2 (c - (p + d))``), in m:

        d_x = -kappa ydot^2 (1 + kappa x) / omega^2 - kappa (1 + kappa x_z) (y - y_z)^2 / 2
        d_y = 2 kappa xdot ydot / ((1 + kappa x) omega^2) + kappa (x - x_z) (y - y_z) / (1 + kappa x)

    Eq 6 keeps ``d_x = -kappa ydot^2 / omega^2`` (``IrfModel``): the centrifugal term at the
    reference radius. This model adds the COM's own radius, the Coriolis term and the second-order
    terms of the ZMP's offset, each a few millimetres at 2 km/h on r 0.67 m. The path's curvature
    is piecewise constant, so the ``kappa_y`` term of a varying radius vanishes within each piece.

    The terms couple the axes. Each cycle linearizes them about the previous cycle's solution, one
    control period on: the forward QP takes ``d_y`` from the last lateral and forward trajectories,
    the lateral QP takes ``d_x`` from this cycle's forward solution and the last lateral one. So
    each cycle still solves two decoupled, warm-started 1-D box QPs.
    """

    name = "irf_full"
    uses_world_legs = True

    def __init__(self, setup: ModelSetup) -> None:
        super().__init__(setup)
        # The last solution per axis (lateral, forward) at its samples 0..N: (c, cdot, p) columns.
        self._previous: tuple[FloatArray, FloatArray] | None = None
        self._at_intervals: tuple[FloatArray, FloatArray] | None = None  # this cycle's, made once
        # This cycle's interval starts on the last solve's clock are the same every cycle: the
        # linear interpolation of the last solution there is a fixed gather and blend.
        h = setup.horizon
        starts = h.t[:-1] + setup.dt
        below = np.clip(np.searchsorted(h.t, starts, side="right") - 1, 0, h.t.size - 2)
        self._blend_index = below.astype(np.intp)
        self._blend = (starts - h.t[below]) / (h.t[below + 1] - h.t[below])

    def remember(self, solutions: list[MpcSolution], state_irf: FloatArray) -> None:
        previous = []
        for a, s in enumerate(solutions):
            rows = np.empty((s.com.size + 1, 3))
            _state_then_samples(state_irf[a], s.com, s.com_vel, s.zmp, rows)
            previous.append(rows)
        self._previous = (previous[0], previous[1])
        self._at_intervals = None

    def memory(self) -> object:
        return self._previous

    def recall(self, memory: object) -> None:
        self._previous, self._at_intervals = memory, None

    def _previous_at_intervals(self, state_irf: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The last solution's (c, cdot, p) of each axis at this cycle's interval starts (N, 3);
        on the first cycle, the state held."""
        if self._at_intervals is not None:
            return self._at_intervals
        n = self.setup.horizon.h.size
        if self._previous is None:
            return np.tile(state_irf[0], (n, 1)), np.tile(state_irf[1], (n, 1))
        lateral, forward = np.empty((n, 3)), np.empty((n, 3))
        for axis, out in zip(self._previous, (lateral, forward), strict=True):  # np.interp, each column
            _blend_rows(axis, self._blend_index, self._blend, out)
        self._at_intervals = (lateral, forward)
        return self._at_intervals

    def _shifts(
        self, lateral: FloatArray, forward: FloatArray, legs_irf: FloatArray, legs_world: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``(d_x, d_y)`` of the docstring from (c, cdot, p) rows of both axes, each with the legs'
        shift as the IRF sees it, minus the legs' shift the QPs already carry (``legs_irf``), m."""
        path, out = self.path, np.empty((lateral.shape[0], 2))
        _full_shifts(
            lateral, forward, np.asarray(legs_irf, float), np.asarray(legs_world, float), path.starts,
            path.kappas, path.seg_heading, self.setup.omega**2, out,
        )  # fmt: skip
        return out[:, 0], out[:, 1]

    def lateral_shift(
        self, state_irf: FloatArray, forward: MpcSolution, legs_irf: FloatArray, legs_world: FloatArray
    ) -> FloatArray:
        lateral, _ = self._previous_at_intervals(state_irf)
        rows = np.empty((forward.com.size, 3))
        _state_then_samples(state_irf[1], forward.com, forward.com_vel, forward.zmp, rows)
        return self._shifts(lateral, rows, legs_irf, legs_world)[0]

    def forward_drift(
        self, state_irf: FloatArray, legs_irf: FloatArray, legs_world: FloatArray
    ) -> FloatArray:
        return self._shifts(*self._previous_at_intervals(state_irf), legs_irf, legs_world)[1]

    def drift_now(self, state_irf: FloatArray, legs_irf: FloatArray, legs_world: FloatArray) -> FloatArray:
        """``_shifts`` of the state now, in scalar arithmetic (the same formulas, each cycle)."""
        (x, xdot, x_p), (y, ydot, y_p) = state_irf.tolist()
        lx, ly = np.asarray(legs_world, float).tolist()
        _, _, alpha, kappa_z = self.path.frame_at(y_p)
        ca, sa = math.cos(alpha), math.sin(alpha)
        d_r, d_t = lx * sa - ly * ca, lx * ca + ly * sa
        if abs(kappa_z) > 1e-9:  # the legs' shift in the IRF (_full_shifts)
            rho = 1.0 / kappa_z + x_p
            sign = float((rho > 0.0) - (rho < 0.0))
            dx = sign * math.hypot(rho + d_r, d_t) - rho
            dy = math.atan2(sign * d_t, sign * (rho + d_r)) / kappa_z
        else:
            dx, dy = d_r, d_t
        kappa = float(self.path.kappa(y))
        x_z, y_z = x_p + dx, y_p + dy
        radius = 1.0 + kappa * x
        omega2 = self.setup.omega**2
        d_x = -kappa * ydot * ydot * radius / omega2 - 0.5 * kappa * (1.0 + kappa * x_z) * (y - y_z) ** 2
        d_y = 2.0 * kappa * xdot * ydot / (radius * omega2) + kappa * (x - x_z) * (y - y_z) / radius
        carried_x, carried_y = np.asarray(legs_irf, float).tolist()
        return np.array([d_x + dx - carried_x, d_y + dy - carried_y])


class WorldModel(PlanModel):
    """The ``world`` baseline: one coupled 2-D QP, its ZMP in a rotated box per sample (the AZR)."""

    name = "world"

    solver_family = "world"

    def __init__(self, setup: ModelSetup) -> None:
        super().__init__(setup)
        self._tail_values: FloatArray | None = None
        self._prepare()

    @property
    def qp(self) -> WorldMpc:
        """The coupled 2-D QP."""
        return self.solvers

    def _build_solvers(self) -> WorldMpc:
        setup, mpc = self.setup, self.setup.config.mpc
        return WorldMpc(
            setup.omega, setup.horizon, setup.weights, mpc.solver_eps_abs, mpc.solver_max_iter, _BOX_ROWS
        )

    def _tails(self) -> FloatArray:
        if self._tail_values is None:
            values = self.zmp_ref_world + self.momentum.world
            key = ("tails", self.name, self.setup.config)
            self._tail_values = self.footsteps.made_once(key, lambda: self.held_tail_integrals(values))
        return self._tail_values

    def _prepare(self) -> None:
        """The ZMP region of every cycle as a rotated box (two two-sided rows: along and across the
        heading), and the world references.

        The box is the IRF's AZR (``footsteps``: the stance sole with its margins in single support,
        moving from one sole to the next in double support, as IS-MPC's moving constraint does) laid
        in the world: centred on the AZR's centre, turned to the path's heading there, and narrowed
        by the sagitta of its length on the turn so that the straight box stays inside the curved
        one. Both models then plan on the same region of the floor, and this one's rows are four
        per sample, as in IS-MPC (a support polygon's padded half-planes, eight rows, took proxsuite
        thousands of iterations at the transitions: README, "The plans' physics").
        """
        fs = self.footsteps
        centre = 0.5 * (fs.zmp_lo + fs.zmp_hi)
        half = 0.5 * (fs.zmp_hi - fs.zmp_lo)  # IRF (lateral, forward) half sizes, m
        centre_world = fs.path.to_world(centre[:, 0], centre[:, 1])
        heading = fs.path.heading(centre[:, 1])
        kappa = fs.path.kappa(centre[:, 1])
        along = half[:, 1] * (1.0 + kappa * centre[:, 0])  # arc length at the centre's radius
        sagitta = np.abs(kappa) * along**2 / (2.0 * np.maximum(1.0 + kappa * centre[:, 0], 1e-6))
        across = np.maximum(half[:, 0] - sagitta, 0.0)
        forward = np.stack([np.cos(heading), np.sin(heading)], axis=1)
        right = np.stack([np.sin(heading), -np.cos(heading)], axis=1)
        self.normals = np.stack([forward, right], axis=1)  # (n, 2, 2)
        middle = np.einsum("nkd,nd->nk", self.normals, centre_world)
        reach = np.stack([along, across], axis=1)
        self.lower, self.upper = middle - reach, middle + reach
        self.zmp_ref_world = fs.path.to_world(fs.zmp_ref[:, 0], fs.zmp_ref[:, 1])
        arc = np.cumsum(fs.vel_ref[:, 1]) * self.setup.dt
        heading = fs.path.heading(arc)
        self.vel_ref_world = fs.vel_ref[:, 1, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)

    def solve(
        self, idx: NDArray[np.intp], k: int, state_irf: FloatArray, state_world: FloatArray
    ) -> list[MpcSolution]:
        tail_value = self._tails()[k]
        ref, normals = self.zmp_ref_world[idx], self.normals[idx]
        lower, upper = self.lower[idx], self.upper[idx]
        if self.shifts:
            move, tail_move = self.shifts.box_offsets(idx, k, "world")
            along = np.einsum("nkd,nd->nk", normals, move)
            ref, lower, upper, tail_value = ref + move, lower + along, upper + along, tail_value + tail_move
        sol = self.qp.solve(
            state_world,
            self.momentum_over(idx, "world"),
            self.vel_ref_world[idx],
            ref,
            normals,
            lower,
            upper,
            tail_value,
        )
        return [sol]

    def input_at(self, solutions: list[MpcSolution], j: int) -> FloatArray:
        return solutions[0].u[j]

    def apply(self, u: FloatArray, k: int) -> None:
        legs = self.momentum.world[min(k, self.momentum.world.shape[0] - 1)]
        self.state_world = self.setup.advance(self.state_world.T, u, legs).T

    def view(self) -> StateView:
        """The world state, and its IRF view; the view's arc length is kept as the next Newton hint."""
        sw, path = self.state_world, self.path
        com_irf = path.to_irf(sw[:, 0], self.state_irf[1, 0])
        zmp_irf = path.to_irf(sw[:, 2], com_irf[1])
        vel_irf = path.velocity_to_irf(com_irf[0], com_irf[1], sw[:, 1])
        self.state_irf[:, 0], self.state_irf[:, 1], self.state_irf[:, 2] = com_irf, vel_irf, zmp_irf
        return StateView(com_irf, vel_irf, zmp_irf, sw[:, 0].copy(), sw[:, 1].copy(), sw[:, 2].copy())

    def com_world(self) -> tuple[FloatArray, FloatArray]:
        return self.state_world[:, 0].copy(), self.state_world[:, 1].copy()

    def with_com(self, com_world: FloatArray, com_vel_world: FloatArray) -> tuple[FloatArray, FloatArray]:
        state_world = self.state_world.copy()
        state_world[:, 0], state_world[:, 1] = com_world, com_vel_world
        return self.state_irf.copy(), state_world

    def zmp_world(self) -> FloatArray:
        return self.state_world[:, 2].copy()

    def set_zmp_world(self, zmp_world: FloatArray) -> None:
        self.state_world[:, 2] = zmp_world

    def predicted_com_world(self, solutions: list[MpcSolution]) -> FloatArray:
        return solutions[0].com

    def predicted_world(
        self, solutions: list[MpcSolution], samples: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        s, n = solutions[0], samples
        along = self.path.to_irf(s.com[:n], np.full(s.com[:n].shape[0], self.state_irf[1, 0]))[:, 1]
        return s.com[:n], s.com_vel[:n], s.zmp[:n], self.path.heading(along)


MODELS: dict[str, type[PlanModel]] = {m.name: m for m in (IrfModel, IrfFullModel, LipModel, WorldModel)}

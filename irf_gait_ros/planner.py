"""The turning-walk planner: footsteps, AZR and MPC run cycle by cycle (the Sec. 4 algorithm).

Each 4 ms control cycle ``k`` (Sec. 4, "The general k-th iteration"):

1. ``irf``/``lip``: solve the forward (``y``) QP of the plain LIP; from its predicted forward speed
   compute the centrifugal shift of Eq 7 along the horizon (``irf`` only; ``lip`` leaves it out, as
   the paper's "previous LIP" did); solve the lateral (``x``) QP with that shift. ``world``: solve
   the coupled 2-D QP in the world frame.
2. Apply the first ZMP velocity for one control period, integrating the LIP exactly.
3. Map the COM, its velocity and the ZMP to the world (heading ``alpha`` from the IRF, Eqs 21-22
   in closed form, see ``irf_frame``).

The planner can run open loop (its own model is the plant, ``irf-gait plan``) or closed loop: every
cycle the COM state may be replaced by a measurement (the simulator, the ROS bridge) while the ZMP
state stays the planner's own. A failed QP mid-walk falls back to the previous solution, shifted
in time, and says so; beyond that solution's horizon it raises InfeasibleError.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.azr import halfplanes
from irf_gait_ros.config import Config
from irf_gait_ros.errors import InfeasibleError, InvalidRequestError
from irf_gait_ros.footsteps import SUPPORT_NAMES, FootstepPlan, plan_footsteps
from irf_gait_ros.lip import centrifugal_shift, discretize
from irf_gait_ros.mpc import AxisMpc, Horizon, MpcSolution, Weights, WorldMpc, tail_weights

FloatArray = NDArray[np.float64]
MODELS = ("irf", "lip", "world")
_POLYGON_ROWS = 8  # the hull of two rectangles has at most 8 edges


@dataclass(frozen=True)
class CycleOutput:
    """The setpoint of one control cycle, for the time ``t`` (s) at its end."""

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


class TurningWalkPlanner:
    """One walk, planned by ``model`` (irf, lip or world) on the footsteps of ``config.gait``."""

    def __init__(
        self, config: Config, model: str | None = None, footsteps: FootstepPlan | None = None
    ) -> None:
        model = model or config.gait.model
        if model not in MODELS:
            raise InvalidRequestError(f"unknown model {model!r}: use one of {', '.join(MODELS)}")
        self.config, self.model = config, model
        self.footsteps = footsteps if footsteps is not None else plan_footsteps(config)
        mpc, omega = config.mpc, config.robot.omega
        self.omega, self.dt = omega, mpc.control_period_s
        self.horizon = Horizon.build(mpc.control_period_s, mpc.horizon_sample_s, mpc.horizon_samples)
        self.tail_count = round(mpc.tail_duration_s / self.dt)
        self.tail_w = tail_weights(omega, self.horizon.length_s, self.dt, self.tail_count)
        self.tail_start = int(self.horizon.control_steps[-1])
        self.step = discretize(omega, self.dt)
        weights = Weights(mpc.weight_com_velocity, mpc.weight_zmp_velocity, mpc.weight_zmp_reference)
        fs = self.footsteps
        self.shift_ref = centrifugal_shift(fs.vel_ref[:, 1], fs.kappa_ref, omega)
        if model == "lip":
            self.shift_ref = np.zeros_like(self.shift_ref)
        if model == "world":
            self.world = WorldMpc(
                omega, self.horizon, weights, mpc.solver_eps_abs, mpc.solver_max_iter, _POLYGON_ROWS
            )
            self._prepare_world()
        else:
            self.axes = [
                AxisMpc(omega, self.horizon, weights, mpc.solver_eps_abs, mpc.solver_max_iter, name)
                for name in ("lateral", "forward")
            ]
        self.reset()

    # ----- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Standstill at the start: COM over the middle of the feet, ZMP under the COM."""
        self.k = 0
        self.state_irf = np.zeros((2, 3))  # rows x (lateral), y (forward): (c, cdot, p)
        self.state_world = np.zeros((2, 3))
        start = self.footsteps.path.to_world(0.0, 0.0)
        self.state_world[:, 0] = start
        self.state_world[:, 2] = start
        self._last: tuple[int, list[MpcSolution]] | None = None
        self.fallbacks = 0
        self._measured: tuple[FloatArray, FloatArray] | None = None

    @property
    def t(self) -> float:
        return self.k * self.dt

    @property
    def done(self) -> bool:
        return self.k >= self.footsteps.samples - 1

    def com_world(self) -> tuple[FloatArray, FloatArray]:
        """The planner's own COM position and velocity (world, m and m/s)."""
        if self.model == "world":
            return self.state_world[:, 0].copy(), self.state_world[:, 1].copy()
        path, s = self.footsteps.path, self.state_irf
        com = path.to_world(s[0, 0], s[1, 0])
        return com, path.velocity_to_world(s[0, 0], s[1, 0], s[0, 1], s[1, 1])

    def heading(self) -> float:
        """COM heading alpha (rad) of the current state."""
        return float(self.footsteps.path.heading(self.state_irf[1, 0]))

    def set_com(self, com_world: FloatArray, com_vel_world: FloatArray) -> None:
        """Replace the COM state by a measurement (world, m and m/s); the ZMP state stays."""
        self.state_irf, self.state_world = self._state_with_com(com_world, com_vel_world)

    def _state_with_com(
        self, com_world: FloatArray, com_vel_world: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Copies of the (IRF, world) states with the COM position and velocity (world) replaced."""
        com_world = np.asarray(com_world, float)[:2]
        com_vel_world = np.asarray(com_vel_world, float)[:2]
        if not (np.all(np.isfinite(com_world)) and np.all(np.isfinite(com_vel_world))):
            raise InvalidRequestError("measured COM state is not finite")
        state_irf, state_world = self.state_irf.copy(), self.state_world.copy()
        if self.model == "world":
            state_world[:, 0], state_world[:, 1] = com_world, com_vel_world
        else:
            path = self.footsteps.path
            xy = path.to_irf(com_world, state_irf[1, 0])
            state_irf[:, 0], state_irf[:, 1] = xy, path.velocity_to_irf(xy[0], xy[1], com_vel_world)
        return state_irf, state_world

    def measure_com(self, com_world: FloatArray, com_vel_world: FloatArray, gain: float) -> None:
        """Start the next cycle's MPC from the measured COM state (world, m and m/s), blended as
        ``model + gain (measured - model)``; the planner's own state is not overwritten.

        The QP's initial COM state is the (blended) measurement, so its first ZMP rate answers the
        robot's real deviation; that rate is then applied to the planner's own LIP state, whose COM
        the joint servos track. Overwriting the state instead (``set_com``) would make the COM
        target follow the servo's lag, and no corrective ZMP would ever be executed.
        """
        model_com, model_vel = self.com_world()
        com = model_com + gain * (np.asarray(com_world, float)[:2] - model_com)
        vel = model_vel + gain * (np.asarray(com_vel_world, float)[:2] - model_vel)
        if not (np.all(np.isfinite(com)) and np.all(np.isfinite(vel))):
            raise InvalidRequestError("measured COM state is not finite")
        self._measured = (com, vel) if gain > 0.0 else None

    def _solve_state(self) -> tuple[FloatArray, FloatArray]:
        """(IRF, world) states the QP starts from: the planner's own, or with the measured COM."""
        if self._measured is None:
            return self.state_irf, self.state_world
        measured, self._measured = self._measured, None
        return self._state_with_com(*measured)

    # ----- one cycle ---------------------------------------------------------------------------
    def cycle(self) -> CycleOutput:
        """Plan and apply one control period; returns the setpoint at its end."""
        start = time.perf_counter()
        fs = self.footsteps
        idx = np.minimum(self.k + self.horizon.control_steps, fs.support.size - 1)
        tail = np.minimum(self.k + self.tail_start + np.arange(self.tail_count), fs.support.size - 1)
        fallback = ""
        state_irf, state_world = self._solve_state()
        try:
            if self.model == "world":
                solutions = self._solve_world(idx, tail, state_world)
            else:
                solutions = self._solve_irf(idx, tail, state_irf)
            self._last = (self.k, solutions)
            u = np.array([s.u[0] for s in solutions]) if self.model != "world" else solutions[0].u[0]
            solve_s = sum(s.solve_time_s for s in solutions)
        except InfeasibleError as exc:
            u, fallback = self._fallback_input(exc), str(exc)
            solve_s = 0.0
        self._apply(u)
        self.k += 1
        out = self._output(solve_s, start, fallback)
        return out

    def _solve_irf(
        self, idx: NDArray[np.intp], tail: NDArray[np.intp], state: FloatArray
    ) -> list[MpcSolution]:
        fs = self.footsteps
        lateral, forward = self.axes
        sy = state[1]
        sol_y = forward.solve(
            sy,
            np.zeros(idx.size),
            fs.vel_ref[idx, 1],
            fs.zmp_ref[idx, 1],
            fs.zmp_lo[idx, 1],
            fs.zmp_hi[idx, 1],
            float(self.tail_w @ fs.zmp_ref[tail, 1]),
        )
        if self.model == "irf":
            # Eq 7 along the horizon from the forward plan: speed and curvature at each interval start.
            speed = np.concatenate([[sy[1]], sol_y.com_vel[:-1]])
            where = np.concatenate([[sy[0]], sol_y.com[:-1]])
            shift = centrifugal_shift(speed, fs.path.kappa(where), self.omega)
        else:
            shift = np.zeros(idx.size)
        sol_x = lateral.solve(
            state[0],
            shift,
            np.zeros(idx.size),
            fs.zmp_ref[idx, 0],
            fs.zmp_lo[idx, 0],
            fs.zmp_hi[idx, 0],
            float(self.tail_w @ (fs.zmp_ref[tail, 0] + self.shift_ref[tail])),
        )
        return [sol_x, sol_y]

    def _prepare_world(self) -> None:
        """Support polygons (with margin) as padded half-planes, and world references, per cycle."""
        fs = self.footsteps
        n = fs.support.size
        self.normals = np.zeros((n, _POLYGON_ROWS, 2))
        self.offsets = np.ones((n, _POLYGON_ROWS))  # padding rows 0 . p <= 1 always hold
        margin = self.config.mpc.zmp_margin_m
        cache: dict[tuple[int, ...], tuple[FloatArray, FloatArray]] = {}
        for i in range(n):
            t = min(i * self.dt, fs.duration_s)
            key = tuple(j for j, f in enumerate(fs.footholds) if f.t_start - 1e-9 <= t <= f.t_end + 1e-9)
            if key not in cache:
                cache[key] = halfplanes(fs.support_polygon(t))
            A, b = cache[key]
            self.normals[i, : len(b)] = A
            self.offsets[i, : len(b)] = b - margin
        self.zmp_ref_world = fs.path.to_world(fs.zmp_ref[:, 0], fs.zmp_ref[:, 1])
        arc = np.cumsum(fs.vel_ref[:, 1]) * self.dt
        heading = fs.path.heading(arc)
        self.vel_ref_world = fs.vel_ref[:, 1, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)

    def _solve_world(
        self, idx: NDArray[np.intp], tail: NDArray[np.intp], state: FloatArray
    ) -> list[MpcSolution]:
        tail_value = self.tail_w @ self.zmp_ref_world[tail]
        sol = self.world.solve(
            state,
            self.vel_ref_world[idx],
            self.zmp_ref_world[idx],
            self.normals[idx],
            self.offsets[idx],
            tail_value,
        )
        return [sol]

    def _fallback_input(self, exc: InfeasibleError) -> FloatArray:
        """The previous solution's input for this moment, when this cycle's QP failed."""
        if self._last is None:
            raise exc
        k0, solutions = self._last
        elapsed = (self.k - k0) * self.dt
        j = int(np.searchsorted(self.horizon.t, elapsed + 1e-12, side="right")) - 1
        if j >= self.horizon.h.size:
            raise InfeasibleError(f"{exc}; the previous solution ran out after {elapsed:.3f} s") from exc
        self.fallbacks += 1
        if self.model == "world":
            return solutions[0].u[j]
        return np.array([s.u[j] for s in solutions])

    def _apply(self, u: FloatArray) -> None:
        """Integrate the LIP exactly over one control period with ZMP velocity ``u``."""
        if self.model == "world":
            self.state_world = self.step(self.state_world.T, u).T
            return
        sy = self.state_irf[1]
        shift = 0.0
        if self.model == "irf":
            shift = float(centrifugal_shift(sy[1], self.footsteps.path.kappa(sy[0]), self.omega))
        self.state_irf[0] = self.step(self.state_irf[0], u[0], shift)
        self.state_irf[1] = self.step(sy, u[1], 0.0)

    def _output(self, solve_s: float, start: float, fallback: str) -> CycleOutput:
        path, fs = self.footsteps.path, self.footsteps
        if self.model == "world":
            sw = self.state_world
            com_irf = path.to_irf(sw[:, 0], self.state_irf[1, 0])
            zmp_irf = path.to_irf(sw[:, 2], com_irf[1])
            vel_irf = path.velocity_to_irf(com_irf[0], com_irf[1], sw[:, 1])
            # Track the IRF view of the world plan (used as the Newton hint next cycle).
            self.state_irf[:, 0], self.state_irf[:, 1], self.state_irf[:, 2] = com_irf, vel_irf, zmp_irf
            com, com_vel, zmp = sw[:, 0].copy(), sw[:, 1].copy(), sw[:, 2].copy()
        else:
            s = self.state_irf
            com_irf, vel_irf, zmp_irf = s[:, 0].copy(), s[:, 1].copy(), s[:, 2].copy()
            com = path.to_world(com_irf[0], com_irf[1])
            com_vel = path.velocity_to_world(com_irf[0], com_irf[1], vel_irf[0], vel_irf[1])
            zmp = path.to_world(zmp_irf[0], zmp_irf[1])
        dzmp = abs(float(centrifugal_shift(vel_irf[1], path.kappa(com_irf[1]), self.omega)))
        k = min(self.k, fs.support.size - 1)
        return CycleOutput(
            t=self.t,
            com=com,
            com_vel=com_vel,
            zmp=zmp,
            com_irf=com_irf,
            com_vel_irf=vel_irf,
            zmp_irf=zmp_irf,
            alpha=float(path.heading(com_irf[1])),
            dzmp=dzmp,
            support=int(fs.support[k]),
            solve_s=solve_s,
            cycle_s=time.perf_counter() - start,
            fallback=fallback,
        )

    def run(self) -> PlanLog:
        """Open loop to the end of the walk; the first row is the initial standstill."""
        log = PlanLog()
        log.rows.append(self._output(0.0, time.perf_counter(), ""))
        while not self.done:
            log.rows.append(self.cycle())
        return log


def support_names(log: PlanLog) -> list[str]:
    return [SUPPORT_NAMES[int(s)] for s in log.array("support")]

"""Receding-horizon, intrinsically stable MPC of the ZMP velocity (Eqs 9, 14-17), solved by proxsuite.

Two problems share the same horizon, the same exact LIP prediction (``lip.py``) and the same
stability constraint:

* :class:`AxisMpc`: one IRF axis (the paper's method: two small decoupled QPs with box constraints).
* :class:`WorldMpc`: the ``world`` baseline, one coupled 2-D QP in the world frame whose ZMP region
  per sample is a box turned to the path's heading (two two-sided rows, along and across it), as
  general linear constraints.

Like ``qpmpc``, each QP is built once (Hessian, prediction matrices, stability row); every control
cycle only the initial state, the references, the bounds and the cost vector change; the solver is
warm-started from the previous solution and returns a small :class:`MpcSolution`.

Horizon: ``N`` intervals, the first one control period long (so the input that is applied for 4 ms
is exactly the optimised one), the rest ``horizon_sample_s`` long. ``p`` is piecewise linear.

Cost (Eqs 16-17 with the method notes' completion), per axis, over samples ``j = 1..N`` weighted by
the length of the interval before them:
``w_v (cdot_j - v_avg_j)^2 + w_p (p_j - p_ref_j)^2``, plus ``w_u h_j u_j^2``.

Stability constraint (Eq 14, corrected; IS-MPC of Scianca et al.): with ``x_u = c + cdot/omega``,

    x_u(t_k) = omega * int_0^inf exp(-omega tau) (p(tau) + d(tau)) dtau,

split into the horizon (linear in ``p_0`` and ``u``, integrated exactly for piecewise-linear ``p``
and piecewise-constant ``d``) and the anticipative tail past the horizon, where ``p`` follows the
reference ZMP of the known future footsteps and ``d`` the shift at the reference speed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.errors import InfeasibleError, InvalidRequestError
from irf_gait_ros.planning.lip import LipTransition, discretize
from irf_gait_ros.planning.qp_solver import proxqp

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Horizon:
    """Interval lengths ``h`` (s) of the horizon and the derived sample times ``t`` (0..N)."""

    h: FloatArray
    t: FloatArray
    control_steps: NDArray[np.intp]  # sample j's time in control periods from now (j = 1..N)

    @classmethod
    def build(cls, control_period_s: float, sample_s: float, samples: int) -> Horizon:
        """The horizon of ``samples`` intervals (the first ``control_period_s``, the rest
        ``sample_s``, s). Computed once per three values (a planner is made for every walk and
        every change, in the planner node too: 0.1-0.2 ms there); each call gets its own arrays."""
        h, t, steps = _horizon_arrays(float(control_period_s), float(sample_s), int(samples))
        return cls(h.copy(), t.copy(), steps.copy())

    @property
    def length_s(self) -> float:
        return float(self.t[-1])


class MpcSolution(NamedTuple):
    """What one solve returns: the inputs and the predicted trajectory at the horizon samples.
    A named tuple, not a frozen dataclass: made every control cycle, where a frozen dataclass's
    per-field ``object.__setattr__`` costs a few microseconds; read-only all the same."""

    u: FloatArray  # (N,) or (N, 2): ZMP velocity per interval, m/s
    com: FloatArray  # predicted COM at samples 1..N, m
    com_vel: FloatArray  # predicted COM velocity, m/s
    zmp: FloatArray  # predicted ZMP, m
    solve_time_s: float
    iterations: int


class _Prediction:
    """Stacked exact predictions ``s_j = Phi_j s0 + G_j u + Psi_j d`` for j = 1..N (one axis)."""

    def __init__(self, omega: float, horizon: Horizon) -> None:
        n = horizon.h.size
        # Two interval lengths (the first period, then the rest): ``discretize`` makes each once.
        self.transitions: list[LipTransition] = [discretize(omega, float(h)) for h in horizon.h]
        self.Phi = np.zeros((n, 3, 3))
        self.G = np.zeros((n, 3, n))
        self.Psi = np.zeros((n, 3, n))
        Phi, G, Psi = np.eye(3), np.zeros((3, n)), np.zeros((3, n))
        for j, transition in enumerate(self.transitions):
            Phi, G, Psi = transition.Ad @ Phi, transition.Ad @ G, transition.Ad @ Psi
            G[:, j] += transition.Bd
            Psi[:, j] += transition.Ed
            self.Phi[j], self.G[j], self.Psi[j] = Phi, G, Psi

    def row(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Component ``k`` (0: COM, 1: COM velocity, 2: ZMP) of every sample, as contiguous arrays."""
        return tuple(np.ascontiguousarray(m[:, k, :]) for m in (self.Phi, self.G, self.Psi))


def _stability_terms(omega: float, horizon: Horizon) -> tuple[FloatArray, float, FloatArray]:
    """Coefficients of Eq 14's horizon part: ``coef . u + p0 * c_p0 + w_d . d``.

    Over interval ``j`` (from ``t_j``, length ``h_j``), ``p = p_j + u_j (tau - t_j)``:
    ``omega int e^{-omega tau} p_j = p_j (e_j - e_{j+1})`` with ``e_j = e^{-omega t_j}``, and
    ``omega int e^{-omega tau} (tau - t_j) = e_j (1 - e^{-omega h_j} (1 + omega h_j)) / omega``.
    """
    e = np.exp(-omega * horizon.t)
    n = horizon.h.size
    w_d = e[:-1] - e[1:]
    ramp = e[:-1] * (1.0 - np.exp(-omega * horizon.h) * (1.0 + omega * horizon.h)) / omega
    coef = np.zeros(n)
    for i in range(n):
        # u_i raises p_j by h_i for every later interval j > i, and ramps p within interval i.
        coef[i] = horizon.h[i] * (e[i + 1] - e[-1]) + ramp[i]
    return coef, float(1.0 - e[-1]), w_d


@lru_cache(maxsize=16)
def _horizon_arrays(control_period_s: float, sample_s: float, samples: int) -> tuple[np.ndarray, ...]:
    h = np.full(samples, sample_s)
    h[0] = control_period_s
    t = np.concatenate([[0.0], np.cumsum(h)])
    steps = np.rint(t[1:] / control_period_s).astype(np.intp)
    if not np.allclose(steps * control_period_s, t[1:], atol=1e-9):
        raise InvalidRequestError("horizon_sample_s must be a whole number of control periods")
    return h, t, steps


def tail_weights(omega: float, horizon_s: float, dt: float, count: int) -> FloatArray:
    """Weights of ``omega int_{T_H}^inf e^{-omega tau} f(tau) dtau`` for ``f`` on a grid of step ``dt``.

    ``f`` is held over each grid interval; the last value is held to infinity. Computed once per
    four values, as ``Horizon.build``; each call gets its own array.
    """
    return _tail_weights(float(omega), float(horizon_s), float(dt), int(count)).copy()


@lru_cache(maxsize=16)
def _tail_weights(omega: float, horizon_s: float, dt: float, count: int) -> FloatArray:
    edges = np.exp(-omega * (horizon_s + dt * np.arange(count + 1)))
    w = edges[:-1] - edges[1:]
    w[-1] = edges[-2]
    return w


PRIMAL_INFEASIBILITY_EPS = 1e-9


def _make_qp(n: int, n_eq: int, n_in: int, eps_abs: float, max_iter: int) -> proxqp.dense.QP:
    qp = proxqp.dense.QP(n, n_eq, n_in)
    qp.settings.eps_abs = eps_abs
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = max_iter
    qp.settings.verbose = False
    # proxsuite's default (1e-4) takes a feasible QP of these units for an infeasible one when its
    # ZMP boxes leave millimetres: the narrow, turned soles of a turn in place gave 34 such false
    # PRIMAL_INFEASIBLE in one walk, every one feasible by an LP (scipy) and solved with this. A
    # truly infeasible QP still ends unsolved (at max_iter) and is reported as such.
    qp.settings.eps_primal_inf = PRIMAL_INFEASIBILITY_EPS
    return qp


def _without_qp(mpc: object) -> dict:
    """An MPC's state for pickling (a walk planned in another process: ``planning/worker.py``):
    all but its solver, which proxsuite does not carry whole (a copy crashed at its first solve);
    the copy builds its own, cold (the first solve is not warm-started)."""
    state = dict(vars(mpc))
    del state["qp"]
    return state


_WARM = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_COLD = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS  # a new QP's first solve


def _enable_warm_start(qp: proxqp.dense.QP) -> None:
    """Solve once cold, then warm-start every later solve from the previous result.

    proxsuite 0.8 crashes when WARM_START_WITH_PREVIOUS_RESULT is asked for before any result exists.
    """
    qp.solve()
    qp.settings.initial_guess = _WARM


_SOLVED = proxqp.QPSolverOutput.PROXQP_SOLVED  # looked up once: the enum's attribute chain costs 1.5 us


def _solve(qp: proxqp.dense.QP, what: str) -> tuple[FloatArray, float, int]:
    start = time.perf_counter()
    qp.solve()
    info = qp.results.info
    if info.status != _SOLVED and qp.settings.initial_guess == _WARM:
        # Warm-started from the previous result, proxsuite can end a feasible QP as infeasible: the
        # closing steps of a turn in place, on one host (an AMD EPYC), PRIMAL_INFEASIBLE after 8
        # iterations where a linear program (scipy) finds it feasible and a cold start solves it in
        # 41. So a failed warm solve is solved again cold, once, before it counts as a failure.
        qp.settings.initial_guess = _COLD
        qp.solve()
        qp.settings.initial_guess = _WARM
        info = qp.results.info
    elapsed = time.perf_counter() - start
    results = qp.results
    if info.status != _SOLVED:
        name = str(info.status).rsplit(".", 1)[-1]
        raise InfeasibleError(
            f"{what}: the QP has no solution ({name}): the support polygon cannot carry this motion"
        )
    return np.array(results.x), elapsed, int(info.iter)


@dataclass(frozen=True)
class Weights:
    com_velocity: float
    zmp_velocity: float
    zmp_reference: float


class _AxisTerms:
    """One axis' condensed LIP over the horizon: its prediction rows, the Eq 16 cost's Hessian and
    gradient, and Eq 14's stability row, shared by the IRF axes and the world model's two axes."""

    def __init__(self, omega: float, horizon: Horizon, weights: Weights) -> None:
        self.omega = omega
        self.pred = _Prediction(omega, horizon)
        self.coef, self.c_p0, self.w_d = _stability_terms(omega, horizon)
        w_sample = horizon.h  # sample j (1..N) is weighted by the interval before it
        self.Phic, self.Gc, self.Psic = self.pred.row(0)
        self.Phiv, self.Gv, self.Psiv = self.pred.row(1)
        self.Phip, self.Gp, _ = self.pred.row(2)
        self.Qv = weights.com_velocity * w_sample
        self.Qp = weights.zmp_reference * w_sample
        self.H = 2.0 * (
            self.Gv.T @ (self.Qv[:, None] * self.Gv)
            + self.Gp.T @ (self.Qp[:, None] * self.Gp)
            + np.diag(weights.zmp_velocity * horizon.h)
        )
        # The same gradient, stability row and trajectory as one matrix each over the stacked
        # inputs, for the control cycle (one product instead of a dozen small ones):
        # g = grad_map @ [s0, shift, vel_ref, zmp_ref], x_u - p0 c_p0 - w_d . d = stab_map @ [s0, shift],
        # [com; com_vel; zmp - p0] = traj_map @ [s0, u, shift].
        n = horizon.h.size
        gv, gp = 2.0 * self.Gv.T * self.Qv, 2.0 * self.Gp.T * self.Qp
        self.grad_map = np.hstack([gv @ self.Phiv + gp @ self.Phip, gv @ self.Psiv, -gv, -gp])
        self.stab_map = np.concatenate([[1.0, 1.0 / omega, -self.c_p0], -self.w_d])
        # Eq 14's horizon part in the ZMP offsets q = Gp u (coef . u = reach . q): with each q_j in
        # its box, the right-hand sides a solution can have lie between two sums (``capture_gap``).
        self.reach = np.linalg.solve(self.Gp.T, self.coef)
        zero = np.zeros((n, n))
        self.traj_map = np.vstack(
            [
                np.hstack([self.Phic, self.Gc, self.Psic]),
                np.hstack([self.Phiv, self.Gv, self.Psiv]),
                np.hstack([np.zeros((n, 3)), self.Gp, zero]),
            ]
        )

    def gradient(
        self, s0: FloatArray, shift: FloatArray, vel_ref: FloatArray, zmp_ref: FloatArray
    ) -> FloatArray:
        """The cost's linear term from the state ``(c, cdot, p)`` and the references (N,)."""
        free_v = self.Phiv @ s0 + self.Psiv @ shift - vel_ref
        free_p = self.Phip @ s0 - zmp_ref
        return 2.0 * (self.Gv.T @ (self.Qv * free_v) + self.Gp.T @ (self.Qp * free_p))

    def stability_rhs(self, s0: FloatArray, shift: FloatArray, tail: float) -> float:
        """Eq 14's right-hand side: ``x_u - p0 c_p0 - w_d . d - tail`` (``coef . u`` equals it)."""
        x_u = s0[0] + s0[1] / self.omega
        return float(x_u - s0[2] * self.c_p0 - self.w_d @ shift - tail)

    def trajectory(
        self, s0: FloatArray, u: FloatArray, shift: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The predicted COM, COM velocity and ZMP at samples 1..N for inputs ``u``."""
        com = self.Phic @ s0 + self.Gc @ u + self.Psic @ shift
        com_vel = self.Phiv @ s0 + self.Gv @ u + self.Psiv @ shift
        return com, com_vel, s0[2] + self.Gp @ u


# The condensed LIP of each (omega, horizon, weights): the same for every walk of a configuration,
# so made once per process and shared, read-only, by every MPC built on it (a planner is built for
# every walk and every change of one; the matrices were a third of its construction).
_TERMS: dict[tuple, _AxisTerms] = {}


def _axis_terms(omega: float, horizon: Horizon, weights: Weights) -> _AxisTerms:
    key = (float(omega), horizon.h.tobytes(), horizon.t.tobytes(), weights)
    if key not in _TERMS:
        _TERMS[key] = _AxisTerms(omega, horizon, weights)
    return _TERMS[key]


_READY, _NOT_FINITE, _EMPTY_REGION = 0, 1, 2
# Where ``AxisMpc.capture_gap`` puts a DCM that has no solution: this share of the range of DCMs
# that have one in from its near end; 0.5, the middle, as far from both ends as the boxes allow (at
# the end itself the solver meets a constraint it cannot leave; at 0.1, the r 0.67 m turn with step
# adjustment took 28.1 N s outward, against 45.0 at 0.5, both axes recaptured; one bisection each).
CAPTURE_MARGIN = 0.5


@kernel("i8(f8[:, ::1], f8[::1], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8, f8[:, ::1])")
def _axis_qp_vectors(
    grad_map: FloatArray, stab_map: FloatArray, state: FloatArray, shift: FloatArray, vel_ref: FloatArray,
    zmp_ref: FloatArray, zmp_lo: FloatArray, zmp_hi: FloatArray, tail: float, out: FloatArray,
) -> int:  # fmt: skip
    """One axis' QP vectors for ``AxisMpc.solve``, written into ``out`` (4, N): the gradient
    ``grad_map @ [s0, shift, vel_ref, zmp_ref]``, the bounds on ``Gp u`` (the ZMP box less ``p0``),
    and in ``out[3, 0]`` the stability row's right-hand side ``stab_map @ [s0, shift] - tail``.
    Returns _READY, or _NOT_FINITE (the state or the shift) or _EMPTY_REGION (a box with ``hi < lo``)."""
    n = shift.size
    stacked = np.empty(3 + 3 * n)
    stacked[:3], stacked[3 : 3 + n] = state, shift
    stacked[3 + n : 3 + 2 * n], stacked[3 + 2 * n :] = vel_ref, zmp_ref
    if not math.isfinite(stacked[: 3 + n].sum()):
        return _NOT_FINITE
    if (zmp_hi - zmp_lo).min() < -1e-12:
        return _EMPTY_REGION
    out[0] = grad_map @ stacked
    p0 = state[2]
    out[1] = zmp_lo - p0
    out[2] = zmp_hi - p0
    out[3, 0] = stab_map @ stacked[: 3 + n] - tail
    return _READY


@kernel("void(f8[:, ::1], f8[:], f8[:], f8[:], f8[:, ::1])")
def _axis_path(
    traj_map: FloatArray, state: FloatArray, u: FloatArray, shift: FloatArray, out: FloatArray
) -> None:
    """The predicted COM, COM velocity and ZMP at samples 1..N, ``traj_map @ [s0, u, shift]``, as
    the rows of ``out`` (3, N). (Written into the caller's array: a kernel's new array costs a
    microsecond to hand back.)"""
    n = u.size
    stacked = np.empty(3 + 2 * n)
    stacked[:3], stacked[3 : 3 + n], stacked[3 + n :] = state, u, shift
    path = traj_map @ stacked
    out[0], out[1], out[2] = path[:n], path[n : 2 * n], path[2 * n :] + state[2]


class AxisMpc:
    """One IRF axis: ``N`` ZMP velocities, ``N`` box rows on the ZMP, one stability row (Eq 14)."""

    def __init__(
        self, omega: float, horizon: Horizon, weights: Weights, eps_abs: float, max_iter: int, name: str
    ) -> None:
        self.omega, self.horizon, self.name = omega, horizon, name
        self.terms = _axis_terms(omega, horizon, weights)
        self._settings = (eps_abs, max_iter)
        self._build_qp()
        # Each solve's gradient, ZMP bounds and stability right-hand side (``_axis_qp_vectors``).
        self._vectors = np.zeros((4, horizon.h.size))
        self._what = f"{name} MPC"
        self._view_vectors()

    def _view_vectors(self) -> None:
        """The views of ``_vectors`` the QP is updated from, made once (and again in a copy of this
        MPC: a pickled view is a copy of its own, no longer a view)."""
        out = self._vectors
        self._qp_vectors = (None, out[0], None, out[3, :1], None, out[1], out[2])

    def _build_qp(self) -> None:
        t, n = self.terms, self.horizon.h.size
        self.qp = _make_qp(n, 1, n, *self._settings)
        self.qp.init(t.H, np.zeros(n), t.coef[None, :], np.zeros(1), t.Gp, -np.ones(n), np.ones(n))
        _enable_warm_start(self.qp)

    def __getstate__(self) -> dict:
        return _without_qp(self)

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._build_qp()
        self._view_vectors()

    def capture_gap(
        self, state: FloatArray, shift: FloatArray, zmp_lo: FloatArray, zmp_hi: FloatArray, tail: float
    ) -> float:
        """How far the DCM ``x_u = c + cdot / omega`` (m) must move for Eq 14 to have a solution
        with the ZMP in its boxes: 0 when it has one, else to ``CAPTURE_MARGIN`` of the way into
        the range it has one for. Eq 14's horizon part is ``reach . q`` over the ZMP offsets
        ``q_j = p_j - p0`` (``Gp u``), each within its box, so the right-hand sides it reaches lie
        between the sums of ``reach_j`` times the box's near and far ends."""
        t = self.terms
        s0 = np.asarray(state, float)
        rhs = t.stability_rhs(s0, np.asarray(shift, float), float(tail))
        lo, hi = np.asarray(zmp_lo, float) - s0[2], np.asarray(zmp_hi, float) - s0[2]
        low = float(np.minimum(t.reach * lo, t.reach * hi).sum())
        high = float(np.maximum(t.reach * lo, t.reach * hi).sum())
        if low - 1e-9 <= rhs <= high + 1e-9:
            return 0.0
        inset = CAPTURE_MARGIN * (high - low)
        return float(np.clip(rhs, low + inset, high - inset) - rhs)

    def solve(
        self,
        state: FloatArray,
        shift: FloatArray,
        vel_ref: FloatArray,
        zmp_ref: FloatArray,
        zmp_lo: FloatArray,
        zmp_hi: FloatArray,
        tail: float,
    ) -> MpcSolution:
        """One receding-horizon solve from ``state = (c, cdot, p)``.

        ``shift`` (N,): Eq 7's ``d`` per interval; ``vel_ref``, ``zmp_ref``, ``zmp_lo``, ``zmp_hi`` (N,) at
        samples 1..N; ``tail``: the anticipative tail integral (m) of ``p_ref + d`` past the horizon.
        """
        s0 = np.asarray(state, float)
        out, t = self._vectors, self.terms
        ready = _axis_qp_vectors(
            t.grad_map, t.stab_map, s0, shift, vel_ref, zmp_ref, zmp_lo, zmp_hi, tail, out
        )
        if ready == _NOT_FINITE:
            raise InvalidRequestError(f"{self.name} MPC: the state or the ZMP shift is not finite")
        if ready == _EMPTY_REGION:
            raise InfeasibleError(f"{self.name} MPC: the allowable ZMP region is empty")
        self.qp.update(*self._qp_vectors)
        u, elapsed, iters = _solve(self.qp, self._what)
        path = np.empty((3, u.size))
        _axis_path(t.traj_map, s0, u, shift, path)
        return MpcSolution(u, path[0], path[1], path[2], elapsed, iters)


class WorldMpc:
    """The ``world`` baseline: (X, Y) coupled through the rotated ZMP regions of the walk.

    Variables ``[u_X (N), u_Y (N)]``; ``K`` two-sided rows per sample (``lower <= n . p <= upper``),
    whose normals rotate with the walk, so the constraint matrix is new every cycle (its sparsity
    pattern is not: a dense block of ``K N`` rows). Each axis is the IRF axes' LIP (``_AxisTerms``).
    """

    def __init__(
        self,
        omega: float,
        horizon: Horizon,
        weights: Weights,
        eps_abs: float,
        max_iter: int,
        rows_per_sample: int,
    ) -> None:
        self.omega, self.horizon, self.K = omega, horizon, rows_per_sample
        n = horizon.h.size
        self.terms = _axis_terms(omega, horizon, weights)
        self.H = np.zeros((2 * n, 2 * n))
        self.H[:n, :n] = self.terms.H
        self.H[n:, n:] = self.terms.H
        A = np.zeros((2, 2 * n))
        A[0, :n] = self.terms.coef
        A[1, n:] = self.terms.coef
        self.A = A
        self.n = n
        self._settings = (eps_abs, max_iter)
        self._build_qp()

    def _build_qp(self) -> None:
        n, rows = self.n, self.n * self.K
        self.qp = _make_qp(2 * n, 2, rows, *self._settings)
        self.qp.init(
            self.H,
            np.zeros(2 * n),
            self.A,
            np.zeros(2),
            np.zeros((rows, 2 * n)),
            -np.ones(rows),
            np.ones(rows),
        )
        _enable_warm_start(self.qp)

    def __getstate__(self) -> dict:
        return _without_qp(self)

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._build_qp()

    def solve(
        self,
        state: FloatArray,
        shift: FloatArray,
        vel_ref: FloatArray,
        zmp_ref: FloatArray,
        normals: FloatArray,
        lower: FloatArray,
        upper: FloatArray,
        tail: FloatArray,
    ) -> MpcSolution:
        """One solve from ``state`` (2, 3) = world X and Y rows of ``(c, cdot, p)``.

        ``shift`` (N, 2): a known ZMP shift ``d`` per interval (the legs' momentum; ``lip.py``);
        ``vel_ref``, ``zmp_ref`` (N, 2); ``normals`` (N, K, 2), ``lower`` and ``upper`` (N, K): the
        allowed ZMP region, ``lower <= n . p <= upper``, at samples 1..N; ``tail`` (2,): anticipative
        tail per axis.
        """
        s = np.asarray(state, float)
        if not np.all(np.isfinite(s)) or not np.all(np.isfinite(shift)):
            raise InvalidRequestError("world MPC: the state or the ZMP shift is not finite")
        n, t = self.n, self.terms
        g = np.concatenate([t.gradient(s[a], shift[:, a], vel_ref[:, a], zmp_ref[:, a]) for a in range(2)])
        b = np.array([t.stability_rhs(s[a], shift[:, a], tail[a]) for a in range(2)])
        # Row (j, k): lower_jk <= n_jk . (p0 + [Gp_j u_X, Gp_j u_Y]) <= upper_jk.
        C = np.concatenate(
            [normals[:, :, 0, None] * t.Gp[:, None, :], normals[:, :, 1, None] * t.Gp[:, None, :]],
            axis=2,
        ).reshape(n * self.K, 2 * n)
        free = normals @ s[:, 2]  # n_jk . p0
        self.qp.update(g=g, b=b, C=C, l=(lower - free).reshape(-1), u=(upper - free).reshape(-1))
        u, elapsed, iters = _solve(self.qp, "world MPC")
        uu = np.stack([u[:n], u[n:]], axis=1)
        axes = [t.trajectory(s[a], uu[:, a], shift[:, a]) for a in range(2)]
        com, com_vel, zmp = (np.stack([axis[k] for axis in axes], axis=1) for k in range(3))
        return MpcSolution(uu, com, com_vel, zmp, elapsed, iters)

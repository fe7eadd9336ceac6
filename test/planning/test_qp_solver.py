"""The MPC's solver build (``planning/qp_solver.py``): proxsuite's baseline build, whose answer to a
QP does not depend on where its buffers land in memory."""

from __future__ import annotations

import numpy as np

from irf_gait_ros.planning.qp_solver import BASELINE_BUILD, BUILD, proxqp


def test_the_mpc_runs_on_proxsuites_baseline_build() -> None:
    import irf_gait_ros.planning.mpc as mpc

    assert BUILD == BASELINE_BUILD
    assert mpc.proxqp is proxqp


def test_fresh_solves_of_one_qp_give_one_answer_to_the_last_bit() -> None:
    """40 fresh solvers of one 30-variable QP (equality and two-sided inequalities, as the MPC's),
    each created after a heap allocation of another size, so their buffers land at other addresses
    (the AVX-512 build gave two distinct answers here in 4 runs of 4)."""
    rng = np.random.default_rng(7)
    n, n_eq, n_in = 30, 1, 30
    m = rng.standard_normal((n, n))
    hessian, gradient = m @ m.T + n * np.eye(n), rng.standard_normal(n)
    a, b = rng.standard_normal((n_eq, n)), rng.standard_normal(n_eq)
    c, bound = rng.standard_normal((n_in, n)), np.full(n_in, 0.3)
    answers, ballast = set(), []
    for _ in range(40):
        ballast.append(np.empty(int(rng.integers(1, 64))))
        qp = proxqp.dense.QP(n, n_eq, n_in)
        qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.verbose = 1e-9, 0.0, False
        qp.init(hessian, gradient, a, b, c, -bound, bound)
        qp.solve()
        assert qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        answers.add(np.asarray(qp.results.x).tobytes())
    assert len(answers) == 1

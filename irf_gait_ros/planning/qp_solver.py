"""ProxQP (proxsuite's dense solver) in its baseline build, so that one QP has one answer everywhere.

proxsuite 0.8 ships its solver three times, built for SSE2 (``proxsuite_pywrap``), AVX2 and
AVX-512, and ``import proxsuite`` loads the widest one the CPU has: AVX-512 on these machines.
That build answers an identical QP in one of two ways to its last bits, by where its work buffers
land in the heap (40 fresh solves of one 30-variable QP in one process gave two distinct answers
in 7 runs of 8). The closed loop carries those bits on: one envelope cell run in two processes
differed at 1e-9 to 1e-7 relative, the fast, tight cells at 1e-3, so a campaign's cells could not
be the same to the last digit wherever they ran (issue 24).

The baseline build's 16-byte vectors always find the 16-byte alignment every heap block has on
x86-64, so its answer does not depend on where anything lands: one answer in 40 fresh solves in
every run (``test/planning/test_qp_solver.py``), and the same ``envelope.json`` from two local
runs and from a Dask cluster. Its cost is within this machine's noise: over one walk, the MPC's
solve took p50 0.088-0.105 ms in three runs, against 0.062-0.088 ms for AVX-512 (two solves per
``irf`` cycle: 0.03 ms at most).

proxsuite picks its build in its ``__init__`` from ``proxsuite.instructionset``'s answers; this
module answers "no AVX" for that one import. One build can be loaded per process (nanobind refuses
to register the solver's types twice), so if ``proxsuite`` was imported before this module, the
build already loaded is used, and :data:`BUILD` says which.
"""

from __future__ import annotations

import sys
import types

BASELINE_BUILD = "proxsuite.proxsuite_pywrap"


def _import_baseline() -> types.ModuleType:
    """``proxsuite``, with its baseline build loaded unless another one already is."""
    if "proxsuite" not in sys.modules:
        no_avx = types.ModuleType("proxsuite.instructionset")
        no_avx.has_AVX512F = no_avx.has_AVX2 = lambda: False  # type: ignore[attr-defined]
        sys.modules[no_avx.__name__] = no_avx
        try:
            import proxsuite
        finally:
            del sys.modules[no_avx.__name__]
        # The real instruction-set probe stays importable as proxsuite.instructionset.
        vars(proxsuite).pop("instructionset", None)
    import proxsuite

    return proxsuite


_proxsuite = _import_baseline()
proxqp = _proxsuite.proxqp
BUILD: str = _proxsuite._submodule.__name__

"""Compiled arithmetic for the control cycle's hot path (numba).

The 4 ms cycle is many small computations on three- to thirty-one-vectors: in numpy each call costs
1-5 us of dispatch for well under a microsecond of work, and the cycle makes hundreds of them
(``irf-gait bench``, profiled on issue 19). The functions that carry most of it are compiled with
numba's ``njit`` and called with numpy arrays: numpy in, numpy out, as the rest of the core.
Pinocchio (kinematics, COM, RNEA) and proxsuite (the QPs) stay as they are: their calls are already
compiled code.

Each kernel is compiled for the one signature it is given, when its module is imported (and cached
on disk: the first process compiles, later ones load it in milliseconds), never lazily in the middle
of a walk: a call with other array types is a TypeError, not a second compilation in the control
cycle. Arrays are C-contiguous float64 (``f8[::1]``, ``f8[:, ::1]``) unless a signature says ``A``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from numba import njit

F = TypeVar("F", bound=Callable)


def kernel(signature: str) -> Callable[[F], F]:
    """The decorated function compiled (nopython, cached) for ``signature`` (numba's notation)."""

    def compile_(function: F) -> F:
        return njit(signature, cache=True, nogil=True)(function)

    return compile_

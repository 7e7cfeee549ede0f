"""Compiled model kernels: numba's ``njit`` behind a decorator that keeps the function's type.

The model equations are written once, as numba-compilable functions on floats and float64
arrays; the nodes, the in-process simulation and the batch sweeps all call these same
compiled functions, so every path computes the same bits. Compiled code is cached next to the
installed sources (first use compiles, later processes load the cache in milliseconds).

``NUMBA_DISABLE_JIT=1`` runs the very same functions as plain Python (for debugging and
coverage); results are then equal to rounding, not bit-equal, to the compiled ones.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])

# No fastmath: IEEE semantics (no reassociation, no FMA contraction) keep the results
# independent of the call site, so graph, in-process and batch runs stay bit-identical.
_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


def kernel(fn: F) -> F:
    """Compile ``fn`` (lazily, at its first call, for the argument types it is called with)."""
    return cast(F, numba.njit(**_OPTIONS)(fn))


def parallel_kernel(fn: F) -> F:
    """Like ``kernel``, with ``prange`` loops spread over the machine's cores."""
    return cast(F, numba.njit(parallel=True, **_OPTIONS)(fn))


prange = numba.prange

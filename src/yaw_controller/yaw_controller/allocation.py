"""Box-constrained quadratic programme: the control allocation's solver (docs/control.md).

    minimise ½ uᵀ H u + fᵀ u   subject to   lo ≤ u ≤ hi,   H symmetric positive definite

for the few variables of one vehicle (n ≤ ``MAX_VARIABLES``), by the primal active-set method
(Nocedal & Wright, *Numerical Optimization*, 2nd ed., sec. 16.5, for bounds alone): solve the
equality-constrained problem on the free variables (Cholesky), step towards its solution until
a bound blocks and fix that variable, or, at the face's optimum, free the fixed variable whose
multiplier has the wrong sign. Every iterate is feasible and the objective falls strictly, so
it ends in finitely many iterations; the iteration cap only bounds the time. The same inputs,
warm start included, give the same bits: no randomness, no tolerance that depends on timing.

The warm start is the last step's solution (controller state, handed over in swaps): its
variables at a bound start fixed there, which in a slowly changing allocation is the final
active set, so one or two solves suffice.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.jit import kernel

Array = npt.NDArray[np.float64]

MAX_VARIABLES = 8
_TOLERANCE = 1e-12  # relative: a multiplier this small counts as zero


@kernel
def _solve_free(h: Array, f: Array, u: Array, state: npt.NDArray[np.int64], x: Array) -> None:
    """x[free] ← the minimiser over the free variables with the fixed ones held (Cholesky of
    H's free block; ``state`` 0 marks a free variable)."""
    n = f.shape[0]
    idx = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if state[i] == 0:
            idx[m] = i
            m += 1
    if m == 0:
        return
    a = np.empty((m, m))
    rhs = np.empty(m)
    for p in range(m):
        i = idx[p]
        acc = -f[i]
        for j in range(n):
            if state[j] != 0:
                acc -= h[i, j] * u[j]
        rhs[p] = acc
        for q in range(m):
            a[p, q] = h[i, idx[q]]
    # Cholesky a = L Lᵀ in place (lower triangle)
    for p in range(m):
        for q in range(p + 1):
            acc = a[p, q]
            for k in range(q):
                acc -= a[p, k] * a[q, k]
            if p == q:
                a[p, p] = np.sqrt(max(acc, 1e-300))
            else:
                a[p, q] = acc / a[q, q]
    for p in range(m):  # L y = rhs
        acc = rhs[p]
        for k in range(p):
            acc -= a[p, k] * rhs[k]
        rhs[p] = acc / a[p, p]
    for p in range(m - 1, -1, -1):  # Lᵀ x = y
        acc = rhs[p]
        for k in range(p + 1, m):
            acc -= a[k, p] * rhs[k]
        rhs[p] = acc / a[p, p]
    for p in range(m):
        x[idx[p]] = rhs[p]


@kernel
def box_qp(h: Array, f: Array, lo: Array, hi: Array, u: Array, max_iterations: int) -> int:
    """Minimise ½uᵀHu + fᵀu over lo ≤ u ≤ hi; ``u`` holds the warm start and gets the
    solution. Returns the iterations taken (``max_iterations``: stopped there, ``u`` feasible
    and better than the start, not proven optimal). Where lo > hi for a variable (bounds that
    contradict each other) it is held at hi."""
    n = f.shape[0]
    state = np.zeros(n, dtype=np.int64)  # 0 free, -1 at lo, +1 at hi
    for i in range(n):
        if hi[i] <= lo[i]:
            u[i] = hi[i]
            state[i] = 2  # pinned: never freed
        elif u[i] <= lo[i]:
            u[i] = lo[i]
            state[i] = -1
        elif u[i] >= hi[i]:
            u[i] = hi[i]
            state[i] = 1
    x = u.copy()
    for iteration in range(max_iterations):
        _solve_free(h, f, u, state, x)
        # the step towards the face's minimiser, cut at the first bound it crosses
        alpha = 1.0
        blocking = -1
        for i in range(n):
            if state[i] != 0:
                continue
            d = x[i] - u[i]
            if d < 0.0 and x[i] < lo[i]:
                a = (lo[i] - u[i]) / d
                if a < alpha:
                    alpha, blocking = a, i
            elif d > 0.0 and x[i] > hi[i]:
                a = (hi[i] - u[i]) / d
                if a < alpha:
                    alpha, blocking = a, i
        for i in range(n):
            if state[i] == 0:
                u[i] = u[i] + alpha * (x[i] - u[i])
        if blocking >= 0:
            if x[blocking] < lo[blocking]:
                u[blocking], state[blocking] = lo[blocking], -1
            else:
                u[blocking], state[blocking] = hi[blocking], 1
            continue
        # the face's optimum: free the fixed variable whose multiplier is most negative
        worst, release = -1, 0.0
        scale = 0.0
        for i in range(n):
            scale = max(scale, abs(f[i]))
        for i in range(n):
            if state[i] != 1 and state[i] != -1:
                continue
            g = f[i]
            for j in range(n):
                g += h[i, j] * u[j]
            wrong = -g if state[i] == -1 else g  # > 0: moving inwards lowers the objective
            if wrong > _TOLERANCE * (1.0 + scale) and wrong > release:
                worst, release = i, wrong
        if worst < 0:
            return iteration + 1
        state[worst] = 0
    return max_iterations

r"""The cone K = R₊^{m₀} × Q^{k₁} × … of :mod:`rfggd_cli.socp.cones`, for the compiled solver.

numba, float64, one problem per call; a cone is given by ``m0`` (the R₊ rows, first) and
``soc`` (int64 array of the second-order cones' sizes, in order).

* ``jordan(x, y, m0, soc, out)``: out = x ∘ y (elementwise on R₊, (xᵀy, x₀ȳ + y₀x̄) per cone);
* ``identity(m0, soc, e)``: the identity e of the Jordan algebra (1 on R₊, (1, 0, …) per cone);
* ``max_step(x, d, m0, soc)``: the largest α ≥ 0 with x + α d ∈ K for x in the interior (+∞ if
  every α is). On a cone, f(α) = (x₀ + αd₀)² − ‖x̄ + αd̄‖² = aα² + 2bα + c with c > 0, and the
  ray leaves the cone at the smallest positive root of f;
* ``violation(x, m0, soc)``: how far x is outside K (0 inside), as in :mod:`rfggd_cli.socp.cones`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def jordan(x, y, m0, soc, out):
    for j in range(m0):
        out[j] = x[j] * y[j]
    a = m0
    for k in soc:
        dot = 0.0
        for i in range(a, a + k):
            dot += x[i] * y[i]
        out[a] = dot
        for i in range(a + 1, a + k):
            out[i] = x[a] * y[i] + y[a] * x[i]
        a += k


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def identity(m0, soc, e):
    for i in range(e.shape[0]):
        e[i] = 0.0
    for j in range(m0):
        e[j] = 1.0
    a = m0
    for k in soc:
        e[a] = 1.0
        a += k


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def max_step(x, d, m0, soc):
    best = np.inf
    for j in range(m0):
        if d[j] < 0.0:
            best = min(best, -x[j] / d[j])
    a = m0
    for k in soc:
        qa = d[a] * d[a]
        qb = x[a] * d[a]
        qc = x[a] * x[a]
        for i in range(a + 1, a + k):
            qa -= d[i] * d[i]
            qb -= x[i] * d[i]
            qc -= x[i] * x[i]
        a += k
        if qa == 0.0:
            if qb < 0.0:
                best = min(best, -qc / (2.0 * qb))
            continue
        disc = qb * qb - qa * qc
        if disc < 0.0:
            continue
        root = np.sqrt(disc)
        for r in ((-qb - root) / qa, (-qb + root) / qa):
            if r > 0.0:
                best = min(best, r)
    return best


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def violation(x, m0, soc):
    worst = 0.0
    for j in range(m0):
        worst = max(worst, -x[j])
    a = m0
    for k in soc:
        ss = 0.0
        for i in range(a + 1, a + k):
            ss += x[i] * x[i]
        worst = max(worst, np.sqrt(ss) - x[a])
        a += k
    return worst

r"""The end of a solve: polish on the working set, then verify the KKT residual (compiled).

On the working set W found by the active-set or proximal-point method, the KKT system of the
*original* problem, [[P, G_Wᵀ, A_Wᵀ], [G_W, 0, 0], [A_W, 0, 0]] [z; λ_W; ν] = [−q; h_W; b], is
solved exactly and the result kept if it is primal feasible with λ_W ≥ 0 (the proximal term
never moves the solution); ``optimal`` is reported only with a KKT residual ≤ ``KKT_TOL``
(:mod:`rfggd_cli.qp._certify`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._active_set import row_tol
from rfggd_cli.qp._certify import kkt_residual
from rfggd_cli.qp._codes import D_KKT, D_SOLVED, D_UNCERTIFIED, NOT_CONVERGED, OPTIMAL
from rfggd_cli.qp._linalg import lu_solve_inplace
from rfggd_cli.qp.status import KKT_TOL


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def polish(P, q, G, h, A, b, act, eq_used, z, lam, nu):
    """Exact KKT solve of the original problem on the working set; True if it verifies."""
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    m = 0
    for i in range(p):
        if act[i]:
            m += 1
    mu = 0
    for k in range(me):
        if eq_used[k]:
            mu += 1
    N = n + m + mu
    K = np.zeros((N, N))
    vec = np.zeros((2, N))  # rhs and the solution (rows stay C-contiguous)
    rhs = vec[0]
    sol = vec[1]
    for i in range(n):
        for j in range(n):
            K[i, j] = 0.5 * (P[i, j] + P[j, i])
        rhs[i] = -q[i]
    a = 0
    rows = np.empty(m + mu, dtype=np.int64)
    for i in range(p):
        if act[i]:
            rows[a] = i
            for j in range(n):
                K[n + a, j] = G[i, j]
                K[j, n + a] = G[i, j]
            rhs[n + a] = h[i]
            a += 1
    for k in range(me):
        if eq_used[k]:
            rows[a] = k
            for j in range(n):
                K[n + a, j] = A[k, j]
                K[j, n + a] = A[k, j]
            rhs[n + a] = b[k]
            a += 1
    if not lu_solve_inplace(K, rhs, sol):
        return False
    lmax = 1.0
    for a in range(m):
        lmax = max(lmax, abs(sol[n + a]))
    for a in range(m):
        if sol[n + a] < -1e-9 * lmax:
            return False
    for i in range(p):
        if act[i]:
            continue
        v = -h[i]
        for j in range(n):
            v += G[i, j] * sol[j]
        if v > row_tol(G, h, sol, i):
            return False
    for j in range(n):
        z[j] = sol[j]
    for i in range(p):
        lam[i] = 0.0
    for k in range(me):
        nu[k] = 0.0
    for a in range(m):
        lam[rows[a]] = max(sol[n + a], 0.0)
    for a in range(m, m + mu):
        nu[rows[a]] = sol[n + a]
    return True


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def verify_optimal(P, q, G, h, A, b, z, lam, nu, aside):
    """OPTIMAL only with a KKT residual ≤ KKT_TOL; a failure after constraints were set aside
    as uncertified-infeasible is reported as such (``UNCERTIFIED``)."""
    if kkt_residual(P, q, G, h, A, b, z, lam, nu) <= KKT_TOL:
        return OPTIMAL, D_SOLVED
    return NOT_CONVERGED, D_UNCERTIFIED if aside > 0 else D_KKT


__all__ = ["polish", "verify_optimal"]

r"""Compiled reverse-mode KKT sensitivities of the fast path (numba, one problem per call).

For a solution (z, λ, ν) with active set A, solve

    [[P, G_Aᵀ, Aᵀ], [G_A, 0, 0], [A, 0, 0]] [w_z; w_λ; w_ν] = [v; 0; 0]

and read off ∂L/∂q = −w_z, ∂L/∂P = −½(w_z zᵀ + z w_zᵀ), ∂L/∂G = −(λ w_zᵀ + w_λ zᵀ), ∂L/∂h = w_λ,
∂L/∂A = −(ν w_zᵀ + w_ν zᵀ), ∂L/∂b = w_ν (the maths and the one-sided conventions are in
:mod:`rfggd_cli.qp.kkt`, whose NumPy least-squares version takes the problems whose system is
singular).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._linalg import lu_solve_inplace


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _vjp_one(P, G, A, z, lam, nu, act, v, dP, dq, dG, dh, dA, db):
    """Reverse-mode KKT sensitivity of one problem on its active set (see qp.kkt).

    Solves [[P, G_Aᵀ, Aᵀ], [G_A, 0, 0], [A, 0, 0]] [w_z; w_λ; w_ν] = [v; 0; 0]; returns False if
    that system is singular (the caller then takes the least-squares path).
    """
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    dq[:] = 0.0
    dP[:, :] = 0.0
    dh[:] = 0.0
    dG[:, :] = 0.0
    db[:] = 0.0
    dA[:, :] = 0.0
    for j in range(n):
        if not np.isfinite(z[j]):
            return True  # no solution: zero gradient
    m = 0
    for i in range(p):
        if act[i]:
            m += 1
    rows = np.empty(m, dtype=np.int64)
    N = n + m + me
    K = np.zeros((N, N))
    vec = np.zeros((2, N))  # rhs and w (rows stay C-contiguous)
    rhs = vec[0]
    w = vec[1]
    for i in range(n):
        for j in range(n):
            K[i, j] = 0.5 * (P[i, j] + P[j, i])
        rhs[i] = v[i]
    a = 0
    for i in range(p):
        if act[i]:
            rows[a] = i
            for j in range(n):
                K[n + a, j] = G[i, j]
                K[j, n + a] = G[i, j]
            a += 1
    for k in range(me):
        for j in range(n):
            K[n + m + k, j] = A[k, j]
            K[j, n + m + k] = A[k, j]
    if not lu_solve_inplace(K, rhs, w):
        return False
    for i in range(n):
        dq[i] = -w[i]
        for j in range(n):
            dP[i, j] = -0.5 * (w[i] * z[j] + z[i] * w[j])
    for a in range(m):
        i = rows[a]
        wl = w[n + a]
        dh[i] = wl
        for j in range(n):
            dG[i, j] = -(lam[i] * w[j] + wl * z[j])
    for k in range(me):
        wn = w[n + m + k]
        db[k] = wn
        for j in range(n):
            dA[k, j] = -(nu[k] * w[j] + wn * z[j])
    return True


@njit(cache=True)
def vjp_batch_into(P, G, A, z, lam, nu, act, v, dP, dq, dG, dh, dA, db, singular):
    """Batched ``_vjp_one`` into preallocated dP, dq, dG, dh, dA, db; marks the problems that
    need the least-squares path in ``singular`` and returns their number."""
    nsing = 0
    for k in range(z.shape[0]):
        singular[k] = not _vjp_one(
            P[k],
            G[k],
            A[k],
            z[k],
            lam[k],
            nu[k],
            act[k],
            v[k],
            dP[k],
            dq[k],
            dG[k],
            dh[k],
            dA[k],
            db[k],
        )
        nsing += singular[k]
    return nsing


def vjp_batch(P, G, A, z, lam, nu, act, v):
    """Batched reverse-mode KKT sensitivities: dP, dq, dG, dh, dA, db, the mask of problems
    that need the least-squares path, and their number."""
    B, n = z.shape
    p = G.shape[1]
    me = A.shape[1]
    out = (
        np.empty((B, n, n)),
        np.empty((B, n)),
        np.empty((B, p, n)),
        np.empty((B, p)),
        np.empty((B, me, n)),
        np.empty((B, me)),
        np.empty(B, dtype=np.bool_),
    )
    nsing = vjp_batch_into(P, G, A, z, lam, nu, act, v, *out)
    return (*out, nsing)

r"""A compiled primal-dual interior point method for small dense SOCPs (numba, one problem a call).

    min ½zᵀPz + qᵀz   s.t.   A z + s = b,   s ∈ K,   dual y ∈ K

(P symmetric, given as its symmetric part). Infeasible start, Mehrotra predictor-corrector on
the AHO linearisation of s ∘ y = σμe: with r_d = Pz + q + Aᵀy, r_p = Az + s − b and
ds = −r_p − A dz eliminated, each direction solves

    [[P, Aᵀ], [−Arw(y) A, Arw(s)]] [dz; dy] = [−r_d; r_c + y ∘ r_p],

r_c = −s ∘ y for the predictor and σμe − s ∘ y − ds_a ∘ dy_a for the corrector (σ = (μ_a/μ)³);
both stay strictly inside K (step 0.99 of the way to its boundary). From z₀ minimising
½zᵀPz + qᵀz + ½‖b − Az‖², s₀ = b − A z₀ shifted into K's interior along e and y₀ = e.
Then Newton's method on the exact KKT equations (μ = 0, each step kept only when it lowers the
residual), as :func:`rfggd_cli.socp.solve.polish` does for Clarabel's answers.

Nothing here is trusted: the residual returned is :func:`rfggd_cli.socp.kkt.kkt_residual`'s, and
:mod:`rfggd_cli.socp.batch` sends every problem above 1e-7 (no convergence, an infeasible or
degenerate problem, a singular direction) to Clarabel.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._linalg import copy_matrix, copy_vector, lu_solve_inplace
from rfggd_cli.socp._cones_jit import identity, jordan, max_step, violation

MAX_ITER = 50


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _residuals(P, q, A, b, z, s, y, rd, rp):
    n, m = q.shape[0], b.shape[0]
    for i in range(n):
        acc = q[i]
        for j in range(n):
            acc += P[i, j] * z[j]
        for r in range(m):
            acc += A[r, i] * y[r]
        rd[i] = acc
    for r in range(m):
        acc = s[r] - b[r]
        for j in range(n):
            acc += A[r, j] * z[j]
        rp[r] = acc


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _newton_matrix(P, A, s, y, m0, soc, M):
    """M = [[P, Aᵀ], [−Arw(y) A, Arw(s)]]."""
    n, m = P.shape[0], A.shape[0]
    for i in range(n + m):
        for j in range(n + m):
            M[i, j] = 0.0
    for i in range(n):
        for j in range(n):
            M[i, j] = P[i, j]
        for r in range(m):
            M[i, n + r] = A[r, i]
    for j in range(m0):
        for c in range(n):
            M[n + j, c] = -y[j] * A[j, c]
        M[n + j, n + j] = s[j]
    a = m0
    for k in soc:
        for c in range(n):
            dot = 0.0
            for i in range(a, a + k):
                dot += y[i] * A[i, c]
            M[n + a, c] = -dot
            for i in range(a + 1, a + k):
                M[n + i, c] = -(y[i] * A[a, c] + y[a] * A[i, c])
        for i in range(a, a + k):
            M[n + a, n + i] = s[i]
            M[n + i, n + a] = s[i]
            M[n + i, n + i] = s[a]
        a += k


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _direction(M, work, rhs, rw, A, rp, d, ds):
    """Solve M d = rhs (M and rhs kept), then ds = −r_p − A dz; False if M is numerically
    singular."""
    copy_matrix(M, work)
    copy_vector(rhs, rw)
    if not lu_solve_inplace(work, rw, d):
        return False
    n = A.shape[1]
    for r in range(A.shape[0]):
        acc = -rp[r]
        for j in range(n):
            acc -= A[r, j] * d[j]
        ds[r] = acc
    return True


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _max_abs(v):
    out = 0.0
    for i in range(v.shape[0]):
        out = max(out, abs(v[i]))
    return out


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def kkt_residual(P, q, A, b, z, s, y, m0, soc, rd, rp, comp):
    """The relative KKT residual of :func:`rfggd_cli.socp.kkt.kkt_residual`."""
    n, m = q.shape[0], b.shape[0]
    pz, az = 0.0, 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += P[i, j] * z[j]
        pz = max(pz, abs(acc))
    for r in range(m):
        acc = 0.0
        for j in range(n):
            acc += A[r, j] * z[j]
        az = max(az, abs(acc))
    _residuals(P, q, A, b, z, s, y, rd, rp)
    jordan(s, y, m0, soc, comp)
    qmax, bmax = _max_abs(q), _max_abs(b)
    worst = _max_abs(rd) / (1.0 + max(qmax, pz))
    worst = max(worst, _max_abs(rp) / (1.0 + max(bmax, az)))
    worst = max(worst, _max_abs(comp) / (1.0 + max(qmax, bmax)))
    worst = max(worst, violation(s, m0, soc) / (1.0 + _max_abs(s)))
    return max(worst, violation(y, m0, soc) / (1.0 + _max_abs(y)))


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _start(P, q, A, b, m0, soc, z, s, y, e, H, rhs):
    """z₀, s₀ (shifted into K's interior along e) and y₀ = e."""
    n, m = q.shape[0], b.shape[0]
    for i in range(n):
        acc = -q[i]
        for r in range(m):
            acc += A[r, i] * b[r]
        rhs[i] = acc
        for j in range(n):
            acc = P[i, j]
            for r in range(m):
                acc += A[r, i] * A[r, j]
            H[i, j] = acc
    if not lu_solve_inplace(H, rhs, z):
        for i in range(n):
            z[i] = 0.0
    for r in range(m):
        acc = b[r]
        for j in range(n):
            acc -= A[r, j] * z[j]
        s[r] = acc
    identity(m0, soc, e)
    shift = violation(s, m0, soc)  # s + t e is inside K for every t > shift
    for r in range(m):
        s[r] += (1.0 + shift) * e[r]
        y[r] = e[r]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _dot(u, v):
    acc = 0.0
    for i in range(u.shape[0]):
        acc += u[i] * v[i]
    return acc


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _interior_point(P, q, A, b, m0, soc, z, s, y, wk):
    """Mehrotra's iterations from the start point; the number taken (MAX_ITER: not converged)."""
    e, rd, rp, comp, corr, rhs, d, ds, dy2, M, work, rw = wk[:12]
    n, m = q.shape[0], b.shape[0]
    nu = m0 + soc.shape[0]
    tol_d = 1e-10 * (1.0 + _max_abs(q))
    tol_p = 1e-10 * (1.0 + _max_abs(b))
    for it in range(MAX_ITER):
        _residuals(P, q, A, b, z, s, y, rd, rp)
        mu = _dot(s, y) / nu
        if _max_abs(rd) <= tol_d and _max_abs(rp) <= tol_p and mu <= 1e-11:
            return it
        _newton_matrix(P, A, s, y, m0, soc, M)
        jordan(s, y, m0, soc, comp)
        jordan(y, rp, m0, soc, corr)  # y ∘ r_p
        for i in range(n):
            rhs[i] = -rd[i]
        for r in range(m):
            rhs[n + r] = -comp[r] + corr[r]
        if not _direction(M, work, rhs, rw, A, rp, d, ds):
            return MAX_ITER
        alpha = min(1.0, max_step(s, ds, m0, soc), max_step(y, d[n:], m0, soc))
        mu_aff = 0.0
        for r in range(m):
            mu_aff += (s[r] + alpha * ds[r]) * (y[r] + alpha * d[n + r])
        sigma = min(1.0, max(0.0, mu_aff / nu / mu)) ** 3
        for r in range(m):
            dy2[r] = d[n + r]
        jordan(ds, dy2, m0, soc, comp)  # ds_a ∘ dy_a
        jordan(s, y, m0, soc, dy2)  # s ∘ y
        for r in range(m):
            rhs[n + r] = sigma * mu * e[r] - dy2[r] - comp[r] + corr[r]
        if not _direction(M, work, rhs, rw, A, rp, d, ds):
            return MAX_ITER
        alpha = min(1.0, 0.99 * min(max_step(s, ds, m0, soc), max_step(y, d[n:], m0, soc)))
        for i in range(n):
            z[i] += alpha * d[i]
        for r in range(m):
            s[r] += alpha * ds[r]
            y[r] += alpha * d[n + r]
    return MAX_ITER


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _polish(P, q, A, b, m0, soc, z, s, y, wk, steps):
    """Newton on F(z, y) = (Pz + q + Aᵀy, (b − Az) ∘ y) = 0, a step kept only if it lowers the
    residual; returns the residual of (z, s, y) as left."""
    _, rd, rp, comp, _, rhs, d, ds, _, M, work, rw, zt, st, yt = wk
    n, m = q.shape[0], b.shape[0]
    best = kkt_residual(P, q, A, b, z, s, y, m0, soc, rd, rp, comp)
    for _ in range(steps):
        if best <= 1e-15:
            break
        for r in range(m):  # s = b − A z exactly
            acc = b[r]
            for j in range(n):
                acc -= A[r, j] * z[j]
            st[r] = acc
        _residuals(P, q, A, b, z, st, y, rd, rp)
        for r in range(m):  # r_p = 0 up to rounding: the Newton step on F(z, y) takes it so
            rp[r] = 0.0
        _newton_matrix(P, A, st, y, m0, soc, M)
        jordan(st, y, m0, soc, comp)
        for i in range(n):
            rhs[i] = -rd[i]
        for r in range(m):
            rhs[n + r] = -comp[r]
        if not _direction(M, work, rhs, rw, A, rp, d, ds):
            break
        for i in range(n):
            zt[i] = z[i] + d[i]
        for r in range(m):
            yt[r] = y[r] + d[n + r]
            acc = b[r]
            for j in range(n):
                acc -= A[r, j] * zt[j]
            st[r] = acc
        res = kkt_residual(P, q, A, b, zt, st, yt, m0, soc, rd, rp, comp)
        if not res < best:
            break
        best = res
        copy_vector(zt, z)
        copy_vector(st, s)
        copy_vector(yt, y)
    return best


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _finite(P, q, A, b):
    n, m = q.shape[0], b.shape[0]
    for i in range(n):
        if not np.isfinite(q[i]):
            return False
        for j in range(n):
            if not np.isfinite(P[i, j]):
                return False
    for r in range(m):
        if not np.isfinite(b[r]):
            return False
        for j in range(n):
            if not np.isfinite(A[r, j]):
                return False
    return True


@njit(cache=True)
def solve_batch(P, q, A, b, m0, soc, z, s, y, residual, iterations):
    """Problem i of the batch: P (B, n, n) symmetric, q (B, n), A (B, m, n), b (B, m) → z, s, y,
    the KKT residual and the interior point iterations (MAX_ITER: not converged)."""
    B, n = q.shape
    m = b.shape[1]
    H = np.empty((n, n))
    wk = (np.empty(m), np.empty(n), np.empty(m), np.empty(m), np.empty(m), np.empty(n + m),
          np.empty(n + m), np.empty(m), np.empty(m), np.empty((n + m, n + m)),
          np.empty((n + m, n + m)), np.empty(n + m), np.empty(n), np.empty(m),
          np.empty(m))  # fmt: skip
    for i in range(B):
        if not _finite(P[i], q[i], A[i], b[i]):
            residual[i] = np.inf
            iterations[i] = MAX_ITER
            continue
        _start(P[i], q[i], A[i], b[i], m0, soc, z[i], s[i], y[i], wk[0], H, wk[5])
        iterations[i] = _interior_point(P[i], q[i], A[i], b[i], m0, soc, z[i], s[i], y[i], wk)
        residual[i] = _polish(P[i], q[i], A[i], b[i], m0, soc, z[i], s[i], y[i], wk, 4)

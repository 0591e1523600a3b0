r"""Compiled kernels of the fast QP path (numba, one problem per call, batches in ``prange``).

Problem:  min_z ½ zᵀPz + qᵀz  s.t.  G z ≤ h,  A z = b,   P symmetric PSD (P = 0 is an LP).

Algorithm
---------
* **Data check**: NaN anywhere, or ±∞ in P, q, G, A, b: status ``failed`` (``NONFINITE``), not
  solved. A row with h_i = +∞ is no constraint (it is never violated, so it never enters the
  working set, and its multiplier is 0); a row with h_i = −∞ can never hold: ``infeasible``.
* **Strictly convex P** (Cholesky succeeds with a sound pivot): the dual active-set method of
  Goldfarb & Idnani with equality constraints and a QR-factorised working set
  (:mod:`rfggd_cli.qp._active_set`).
* **PSD P, LPs included**: the proximal-point method
  z_{k+1} = argmin ½zᵀPz + qᵀz + (ρ/2)‖z − z_k‖²  s.t. Gz ≤ h, Az = b,
  each subproblem strictly convex and solved by Goldfarb–Idnani. For LPs it terminates finitely
  (Ferris 1991); in practice one or two outer steps.
* **Polish** (every path): on the working set W found above, the KKT system of the *original*
  problem, [[P, G_Wᵀ, A_Wᵀ], [G_W, 0, 0], [A_W, 0, 0]] [z; λ_W; ν] = [−q; h_W; b], is solved
  exactly and the result kept if it is primal feasible with λ_W ≥ 0. ρ never moves the solution.
* **n = 1 without equalities** (the car): the feasible set is an interval; solved in closed form.
  Its infeasibility test lo > hi + 1e-10·(1 + |lo| + |hi|) is itself the certificate
  y = e_lo/|g_lo| + e_hi/g_hi (Gᵀy = 0, hᵀy = hi − lo < 0): the bounds h_i/g_i carry a relative
  rounding error of one ulp, far inside the 1e-10 margin, so the test is exact.
* **Unboundedness** (PSD P only): an iterate step d = z_{k+1} − z_k with Pd = 0, Gd ≤ 0, Ad = 0,
  qᵀd < 0 is a certificate (a recession direction of descent on a non-empty feasible set).
* **Verification** (:mod:`rfggd_cli.qp._certify`): ``optimal`` only with a KKT residual
  ≤ ``KKT_TOL``; ``infeasible`` only with a Farkas certificate that passes its float64 check.
  Anything else is returned as ``FAILED`` with a detail code, and the caller re-solves that
  problem with Clarabel (:mod:`rfggd_cli.qp.batch`).

Status codes are those of :class:`~rfggd_cli.qp.status.QPStatus`, detail codes those of
:class:`~rfggd_cli.qp.status.QPDetail`.
"""

from __future__ import annotations

import os

import numba
import numpy as np
from numba import njit, prange

# numba's own work queue: OpenMP worker threads spin after each parallel region and take the
# core from the Python thread that builds the next step's QPs (seen as 5x slower sweeps).
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "workqueue"

from rfggd_cli.qp import threads
from rfggd_cli.qp._active_set import dual_active_set, row_tol
from rfggd_cli.qp._certify import is_recession_descent, kkt_residual
from rfggd_cli.qp._linalg import cholesky, inverse_transpose_lower, lu_solve_inplace
from rfggd_cli.qp.status import KKT_TOL, QPDetail, QPStatus

# plain ints for the compiled code (numba freezes module-level ints as constants)
OPTIMAL = int(QPStatus.OPTIMAL)
INFEASIBLE = int(QPStatus.INFEASIBLE)
UNBOUNDED = int(QPStatus.UNBOUNDED)
NOT_CONVERGED = int(QPStatus.FAILED)
D_SOLVED = int(QPDetail.SOLVED)
D_CERTIFIED = int(QPDetail.CERTIFIED)
D_NONFINITE = int(QPDetail.NONFINITE)
D_NEG_INF = int(QPDetail.NEG_INF_BOUND)
D_NOT_CONVERGED = int(QPDetail.NOT_CONVERGED)
D_UNCERTIFIED = int(QPDetail.UNCERTIFIED)
D_KKT = int(QPDetail.KKT_RESIDUAL)
POLISH_ALWAYS_MAX = 200  # n + p + m up to which the strictly convex path always polishes


@njit(cache=True)
def _data_check(P, q, G, h, A, b):
    """(-1, 0) when the data can be solved, else the (status, detail) to report."""
    n = q.shape[0]
    # fast path: a sum is finite only if no term is NaN or ±inf (overflow of the sum itself
    # only sends the check to the entry-by-entry pass below)
    s = 0.0
    for i in range(n):
        s += q[i]
        for j in range(n):
            s += P[i, j]
    for k in range(A.shape[0]):
        s += b[k]
        for j in range(n):
            s += A[k, j]
    hmin = np.inf
    for i in range(G.shape[0]):
        hmin = min(hmin, h[i])
        if h[i] != h[i]:
            hmin = np.nan
            break
        for j in range(n):
            s += G[i, j]
    if np.isfinite(s) and hmin > -np.inf:
        return -1, 0
    for i in range(n):
        if not np.isfinite(q[i]):
            return NOT_CONVERGED, D_NONFINITE
        for j in range(n):
            if not np.isfinite(P[i, j]):
                return NOT_CONVERGED, D_NONFINITE
    for k in range(A.shape[0]):
        if not np.isfinite(b[k]):
            return NOT_CONVERGED, D_NONFINITE
        for j in range(n):
            if not np.isfinite(A[k, j]):
                return NOT_CONVERGED, D_NONFINITE
    neg = False
    for i in range(G.shape[0]):
        if np.isnan(h[i]):
            return NOT_CONVERGED, D_NONFINITE
        for j in range(n):
            if not np.isfinite(G[i, j]):
                return NOT_CONVERGED, D_NONFINITE
        if h[i] == -np.inf:
            neg = True
    if neg:
        return INFEASIBLE, D_NEG_INF
    return -1, 0


@njit(cache=True)
def _polish(P, q, G, h, A, b, act, eq_used, z, lam, nu):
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


@njit(cache=True)
def _solve_1d(P, q, G, h, z, lam):
    """n = 1 in closed form: the feasible set is an interval [lo, hi] (the car's LP).

    Minimise ½Pz² + qz over it; the binding constraint carries λ = −(Pz + q)/g (one constraint
    per side, the first of the tightest, so the multipliers are a basis as in the general path).
    The data check of ``_data_check`` is done in the same pass over the rows. Returns
    (status, detail); ``optimal`` still has to pass ``_verify_1d``.
    """
    p = G.shape[0]
    lo, hi = -np.inf, np.inf
    ilo, ihi = -1, -1
    a = 0.5 * (P[0, 0] + P[0, 0])
    if not (np.isfinite(a) and np.isfinite(q[0])):
        return NOT_CONVERGED, D_NONFINITE
    zero_row_violated = False
    neg = False
    for i in range(p):
        lam[i] = 0.0
        g = G[i, 0]
        hv = h[i]
        if not np.isfinite(g) or hv != hv:
            return NOT_CONVERGED, D_NONFINITE
        if hv == -np.inf:
            neg = True
        elif g > 0.0:
            bnd = hv / g
            if bnd < hi:
                hi, ihi = bnd, i
        elif g < 0.0:
            bnd = hv / g
            if bnd > lo:
                lo, ilo = bnd, i
        elif hv < -1e-10 * (1.0 + abs(hv)):
            zero_row_violated = True  # 0 ≤ h_i violated
    if neg:
        return INFEASIBLE, D_NEG_INF
    if zero_row_violated or lo > hi + 1e-10 * (1.0 + abs(lo) + abs(hi)):
        return INFEASIBLE, D_CERTIFIED
    if a > 0.0:
        zc = -q[0] / a
    elif q[0] > 0.0:
        zc = -np.inf
    elif q[0] < 0.0:
        zc = np.inf
    else:
        zc = lo if lo > -np.inf else (hi if hi < np.inf else 0.0)
    if zc <= lo:
        if lo == -np.inf:
            return UNBOUNDED, D_CERTIFIED
        z[0] = lo
    elif zc >= hi:
        if hi == np.inf:
            return UNBOUNDED, D_CERTIFIED
        z[0] = hi
    else:
        z[0] = zc
    grad = a * z[0] + q[0]  # stationarity: grad + Σ λ_i g_i = 0
    if grad < 0.0 and ihi >= 0 and z[0] == hi:
        lam[ihi] = -grad / G[ihi, 0]
    elif grad > 0.0 and ilo >= 0 and z[0] == lo:
        lam[ilo] = -grad / G[ilo, 0]
    return OPTIMAL, D_SOLVED


@njit(cache=True)
def _verify_1d(P, q, G, h, z, lam):
    """The KKT check of :mod:`rfggd_cli.qp._certify` for the 1-D closed form, in one pass."""
    a = P[0, 0]
    stat = a * z[0] + q[0]
    big = max(abs(a * z[0]), abs(q[0]))
    lmax = 0.0
    for i in range(G.shape[0]):
        lmax = max(lmax, lam[i])
    res = 0.0
    for i in range(G.shape[0]):
        if lam[i] != 0.0:
            gl = G[i, 0] * lam[i]
            stat += gl
            big = max(big, abs(gl))
        if h[i] == np.inf:
            continue
        gz = G[i, 0] * z[0]
        sc = 1.0 + abs(h[i]) + abs(gz)
        slack = h[i] - gz
        res = max(res, max(-slack, 0.0) / sc, lam[i] * abs(slack) / ((1.0 + lmax) * sc))
    res = max(res, abs(stat) / (1.0 + big))
    if res <= KKT_TOL:
        return OPTIMAL, D_SOLVED
    return NOT_CONVERGED, D_KKT


@njit(cache=True)
def _verify_optimal(P, q, G, h, A, b, z, lam, nu, aside):
    """OPTIMAL only with a KKT residual ≤ KKT_TOL; a failure after constraints were set aside
    as uncertified-infeasible is reported as such (``UNCERTIFIED``)."""
    if kkt_residual(P, q, G, h, A, b, z, lam, nu) <= KKT_TOL:
        return OPTIMAL, D_SOLVED
    return NOT_CONVERGED, D_UNCERTIFIED if aside > 0 else D_KKT


@njit(cache=True)
def solve_one(P, q, G, h, A, b, z, lam, nu, act, max_outer):
    """Solve one QP; writes z, λ, ν, act (working set) and returns (status, detail)."""
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    for i in range(p):
        lam[i] = 0.0
        act[i] = False
    for k in range(me):
        nu[k] = 0.0
    if n == 1 and me == 0:
        st, det = _solve_1d(P, q, G, h, z, lam)
        if st == OPTIMAL:
            return _verify_1d(P, q, G, h, z, lam)
        return st, det
    st, det = _data_check(P, q, G, h, A, b)
    if st >= 0:
        return st, det
    H = np.empty((n, n))
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            H[i, j] = 0.5 * (P[i, j] + P[j, i])
    if cholesky(H, L):
        st, det = _strictly_convex(P, q, G, h, A, b, L, z, lam, nu, act)
        if st != NOT_CONVERGED:
            return st, det
        # an ill-conditioned H can defeat the dual method (iterates of 1e10 that cancel): the
        # proximal-point path works on the well-conditioned H + ρI; keep the first verdict if
        # it does not settle the problem either
        st2, det2 = _proximal_point(P, q, G, h, A, b, H, z, lam, nu, act, max_outer)
        if st2 != NOT_CONVERGED:
            return st2, det2
        return st, det
    return _proximal_point(P, q, G, h, A, b, H, z, lam, nu, act, max_outer)


@njit(cache=True)
def _strictly_convex(P, q, G, h, A, b, L, z, lam, nu, act):
    """Goldfarb–Idnani on P = L Lᵀ, polish, verification."""
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    J = np.empty((n, n))
    y = np.empty(p)
    ynu = np.empty(me)
    eq_used = np.zeros(me, dtype=np.bool_)
    max_gi = 10 * (n + p + me) + 50
    inverse_transpose_lower(L, J)
    st, aside = dual_active_set(J, q, G, h, A, b, z, lam, nu, act, eq_used, y, ynu, max_gi)
    if st == OPTIMAL:
        # large problems: the QR-factorised dual method is already accurate; the O((n+m)³)
        # polish runs only if its answer does not verify
        large = n + p + me > POLISH_ALWAYS_MAX
        if large and _verify_optimal(P, q, G, h, A, b, z, lam, nu, 0)[0] == OPTIMAL:
            return OPTIMAL, D_SOLVED
        _polish(P, q, G, h, A, b, act, eq_used, z, lam, nu)
        return _verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
    if st == INFEASIBLE:
        return st, D_CERTIFIED
    return st, D_NOT_CONVERGED


@njit(cache=True)
def _proximal_point(P, q, G, h, A, b, H, z, lam, nu, act, max_outer):
    """Proximal-point iterations with Goldfarb–Idnani subproblems on H + ρI (H = sym(P))."""
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    y = np.empty(p)
    ynu = np.empty(me)
    eq_used = np.zeros(me, dtype=np.bool_)
    max_gi = 10 * (n + p + me) + 50
    scale = 1.0
    for i in range(n):
        scale = max(scale, abs(H[i, i]))
        scale = max(scale, abs(q[i]))
    rho = 1e-4 * scale
    Hr = H.copy()
    for i in range(n):
        Hr[i, i] += rho
    L = np.zeros((n, n))
    if not cholesky(Hr, L):
        return NOT_CONVERGED, D_NOT_CONVERGED
    J0 = np.empty((n, n))
    J = np.empty((n, n))
    inverse_transpose_lower(L, J0)
    zk = np.zeros(n)
    c = np.empty(n)
    d = np.empty(n)
    zc = np.empty(n)
    lc = np.empty(p)
    nc = np.empty(me)
    for _ in range(max_outer):
        for j in range(n):
            c[j] = q[j] - rho * zk[j]
        J[:, :] = J0
        st, aside = dual_active_set(J, c, G, h, A, b, z, lam, nu, act, eq_used, y, ynu, max_gi)
        if st == INFEASIBLE:
            return st, D_CERTIFIED
        if st != OPTIMAL:
            return st, D_NOT_CONVERGED
        zc[:] = z
        lc[:] = lam
        nc[:] = nu
        if _polish(P, q, G, h, A, b, act, eq_used, z, lam, nu):
            st, det = _verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
            if st == OPTIMAL:
                return st, det
        z[:] = zc
        lam[:] = lc
        nu[:] = nc
        # a non-unique solution (singular KKT system: no polish) is accepted as soon as the
        # iterate itself verifies: its stationarity error is ρ‖z − z_k‖
        st, det = _verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
        if st == OPTIMAL:
            return st, det
        dn = 0.0
        zn = 1.0
        for j in range(n):
            d[j] = z[j] - zk[j]
            dn = max(dn, abs(d[j]))
            zn = max(zn, abs(z[j]))
        if is_recession_descent(P, q, G, h, A, d):
            return UNBOUNDED, D_CERTIFIED
        if dn <= 1e-13 * zn:
            return _verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
        zk[:] = z
    return NOT_CONVERGED, D_NOT_CONVERGED


@njit(cache=True)
def _solve_and_mark(P, q, G, h, A, b, z, lam, nu, act, max_outer, act_tol):
    """solve_one, then NaN-out failures and set act = {λ_i > τ}, τ = act_tol · max(1, ‖λ‖_∞)."""
    st, det = solve_one(P, q, G, h, A, b, z, lam, nu, act, max_outer)
    p = lam.shape[0]
    if st != OPTIMAL:
        for j in range(z.shape[0]):
            z[j] = np.nan
        for i in range(p):
            lam[i] = np.nan
            act[i] = False
        for k in range(nu.shape[0]):
            nu[k] = np.nan
        return st, det
    lmax = 1.0
    for i in range(p):
        lmax = max(lmax, lam[i])
    for i in range(p):
        act[i] = lam[i] > act_tol * lmax
    return st, det


@njit(cache=True)
def _solve_range(P, q, G, h, A, b, z, lam, nu, act, status, detail, max_outer, act_tol):
    """Serial batch; returns the number of problems not solved to ``optimal``."""
    bad = 0
    for k in range(P.shape[0]):
        status[k], detail[k] = _solve_and_mark(
            P[k], q[k], G[k], h[k], A[k], b[k], z[k], lam[k], nu[k], act[k], max_outer, act_tol
        )
        if status[k] != OPTIMAL:
            bad += 1
    return bad


@njit(cache=True, parallel=True)
def _solve_parallel(P, q, G, h, A, b, z, lam, nu, act, status, detail, max_outer, nchunks, act_tol):
    B = P.shape[0]
    size = (B + nchunks - 1) // nchunks
    for c in prange(nchunks):
        lo = c * size
        hi = min(B, lo + size)
        for k in range(lo, hi):
            status[k], detail[k] = _solve_and_mark(
                P[k],
                q[k],
                G[k],
                h[k],
                A[k],
                b[k],
                z[k],
                lam[k],
                nu[k],
                act[k],
                max_outer,
                act_tol,
            )


def solve_batch(
    P, q, G, h, A, b, *, max_outer: int = 200, parallel_threshold: int = 256, act_tol: float = 1e-9
):
    """Solve a batch (B,n,n), (B,n), (B,p,n), (B,p), (B,m,n), (B,m) of float64 C arrays.

    Returns z (B, n), λ (B, p), ν (B, m) (NaN unless optimal), act (B, p) bool (the active set
    {λ_i > τ} used for differentiation), status (B,) int8, detail (B,) int8 codes and the
    number of problems that are not ``optimal``.
    """
    B, n = q.shape
    p = h.shape[1]
    me = b.shape[1]
    z = np.empty((B, n))
    lam = np.empty((B, p))
    nu = np.empty((B, me))
    act = np.zeros((B, p), dtype=np.bool_)
    status = np.empty(B, dtype=np.int8)
    detail = np.empty(B, dtype=np.int8)
    limit = threads.thread_limit()  # local Dask workers batch on their share of the cores
    if B >= parallel_threshold and (limit is None or limit > 1):
        if limit is not None:
            numba.set_num_threads(min(limit, numba.config.NUMBA_NUM_THREADS))
        _solve_parallel(P, q, G, h, A, b, z, lam, nu, act, status, detail, max_outer, 16, act_tol)
        bad = int(np.count_nonzero(status))
    else:
        bad = _solve_range(P, q, G, h, A, b, z, lam, nu, act, status, detail, max_outer, act_tol)
    return z, lam, nu, act, status, detail, bad

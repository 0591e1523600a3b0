r"""Compiled kernels of the fast QP path (numba, one problem per call, large batches in threads).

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
* **Polish** (every path; :mod:`rfggd_cli.qp._polish`): on the working set W found above, the
  KKT system of the *original* problem is solved exactly and the result kept if it is primal
  feasible with λ_W ≥ 0. ρ never moves the solution.
* **n = 1 without equalities** (the car): the feasible set is an interval; solved in closed form
  (:mod:`rfggd_cli.qp._one_variable`), its infeasibility test exact.
* **Unboundedness** (PSD P only): an iterate step d = z_{k+1} − z_k with Pd = 0, Gd ≤ 0, Ad = 0,
  qᵀd < 0 is a certificate (a recession direction of descent on a non-empty feasible set).
* **Verification** (:mod:`rfggd_cli.qp._certify`): ``optimal`` only with a KKT residual
  ≤ ``KKT_TOL``; ``infeasible`` only with a Farkas certificate that passes its float64 check.
  Anything else is returned as ``FAILED`` with a detail code, and the caller re-solves that
  problem with Clarabel (:mod:`rfggd_cli.qp.batch`).

Status codes are those of :class:`~rfggd_cli.qp.status.QPStatus`, detail codes those of
:class:`~rfggd_cli.qp.status.QPDetail`.

Compilation
-----------
numba compiles a kernel with everything it calls, and a first run pays for it, so the kernels
are cut where a run can do without a part: :func:`_solve_range` (one batch, serial; a large
batch in slices on threads, as it releases the GIL, instead of a second ``parallel=True``
copy of the whole solver) settles every problem with a strictly convex P; the proximal-point
path is :func:`_solve_proximal`, compiled only when a problem needs it (a CBF-CLF-QP with a
positive definite P never does). The helpers carry no Python wrapper
(``no_cpython_wrapper``): only compiled code calls them. Measured in
:mod:`rfggd_cli.qp.compiling`.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from rfggd_cli.qp import threads
from rfggd_cli.qp._active_set import dual_active_set
from rfggd_cli.qp._certify import is_recession_descent
from rfggd_cli.qp._codes import (
    D_CERTIFIED,
    D_NEG_INF,
    D_NONFINITE,
    D_NOT_CONVERGED,
    D_SOLVED,
    INFEASIBLE,
    NOT_CONVERGED,
    OPTIMAL,
    UNBOUNDED,
)
from rfggd_cli.qp._linalg import cholesky, copy_matrix, copy_vector, inverse_transpose_lower
from rfggd_cli.qp._one_variable import solve_1d, verify_1d
from rfggd_cli.qp._polish import polish, verify_optimal
from rfggd_cli.qp.compiling import note_compiling

POLISH_ALWAYS_MAX = 200  # n + p + m up to which the strictly convex path always polishes
CHUNKS = 16  # slices of a large batch, shared out among the threads
_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
PROXIMAL = -2  # status of a problem left for the proximal-point kernel (never returned)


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


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def solve_one(P, q, G, h, A, b, z, lam, nu, act):
    """Solve one QP; writes z, λ, ν, act (working set) and returns (status, detail), or
    (PROXIMAL, ·) when P is only PSD or the dual method did not converge: the problem is then
    for :func:`_solve_proximal`, compiled only when a problem needs it."""
    n = P.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    for i in range(p):
        lam[i] = 0.0
        act[i] = False
    for k in range(me):
        nu[k] = 0.0
    if n == 1 and me == 0:
        st, det = solve_1d(P, q, G, h, z, lam)
        if st == OPTIMAL:
            return verify_1d(P, q, G, h, z, lam)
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
        # proximal-point path works on the well-conditioned H + ρI (its verdict "not
        # converged" is this path's, D_NOT_CONVERGED, so it is the answer either way)
    return PROXIMAL, D_NOT_CONVERGED


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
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
        if large and verify_optimal(P, q, G, h, A, b, z, lam, nu, np.int64(0))[0] == OPTIMAL:
            return OPTIMAL, D_SOLVED
        polish(P, q, G, h, A, b, act, eq_used, z, lam, nu)
        return verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
    if st == INFEASIBLE:
        return st, D_CERTIFIED
    return st, D_NOT_CONVERGED


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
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
        copy_matrix(J0, J)
        st, aside = dual_active_set(J, c, G, h, A, b, z, lam, nu, act, eq_used, y, ynu, max_gi)
        if st == INFEASIBLE:
            return st, D_CERTIFIED
        if st != OPTIMAL:
            return st, D_NOT_CONVERGED
        copy_vector(z, zc)
        copy_vector(lam, lc)
        copy_vector(nu, nc)
        if polish(P, q, G, h, A, b, act, eq_used, z, lam, nu):
            st, det = verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
            if st == OPTIMAL:
                return st, det
        copy_vector(zc, z)
        copy_vector(lc, lam)
        copy_vector(nc, nu)
        # a non-unique solution (singular KKT system: no polish) is accepted as soon as the
        # iterate itself verifies: its stationarity error is ρ‖z − z_k‖
        st, det = verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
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
            return verify_optimal(P, q, G, h, A, b, z, lam, nu, aside)
        copy_vector(z, zk)
    return NOT_CONVERGED, D_NOT_CONVERGED


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _mark(st, z, lam, nu, act, act_tol):
    """NaN-out a failure, else set act = {λ_i > τ}, τ = act_tol · max(1, ‖λ‖_∞)."""
    p = lam.shape[0]
    if st != OPTIMAL:
        for j in range(z.shape[0]):
            z[j] = np.nan
        for i in range(p):
            lam[i] = np.nan
            act[i] = False
        for k in range(nu.shape[0]):
            nu[k] = np.nan
        return
    lmax = 1.0
    for i in range(p):
        lmax = max(lmax, lam[i])
    for i in range(p):
        act[i] = lam[i] > act_tol * lmax


@njit(cache=True, nogil=True)
def _solve_range(P, q, G, h, A, b, z, lam, nu, act, status, detail, act_tol):
    """Serial batch; returns the number of problems not solved to ``optimal`` (those left
    ``PROXIMAL`` among them)."""
    bad = 0
    for k in range(P.shape[0]):
        st, det = solve_one(P[k], q[k], G[k], h[k], A[k], b[k], z[k], lam[k], nu[k], act[k])
        status[k], detail[k] = st, det
        if st != PROXIMAL:
            _mark(st, z[k], lam[k], nu[k], act[k], act_tol)
        if st != OPTIMAL:
            bad += 1
    return bad


@njit(cache=True, nogil=True)
def _solve_proximal(P, q, G, h, A, b, z, lam, nu, act, status, detail, index, max_outer,
                    act_tol):  # fmt: skip
    """The problems ``index`` of a batch (left ``PROXIMAL`` by :func:`_solve_range`) by the
    proximal-point path on H = sym(P)."""
    n = P.shape[1]
    H = np.empty((n, n))
    for k in index:
        for i in range(n):
            for j in range(n):
                H[i, j] = 0.5 * (P[k, i, j] + P[k, j, i])
        st, det = _proximal_point(P[k], q[k], G[k], h[k], A[k], b[k], H, z[k], lam[k], nu[k],
                                  act[k], max_outer)  # fmt: skip
        status[k], detail[k] = st, det
        _mark(st, z[k], lam[k], nu[k], act[k], act_tol)


def solve_into(arrays: tuple, max_outer: int, act_tol: float, workers: int = 1) -> int:
    """Solve the batch ``arrays`` = (P, q, G, h, A, b, z, λ, ν, act, status, detail) in place
    (:func:`solve_batch`), in ``workers`` threads; returns the number not ``optimal``."""
    note_compiling(_solve_range)
    if workers > 1:
        _solve_threads(workers, arrays, act_tol)
        bad = int(np.count_nonzero(arrays[10]))
    else:
        bad = _solve_range(*arrays, act_tol)
    if bad:
        index = np.flatnonzero(arrays[10] == PROXIMAL)
        if index.size:
            note_compiling(_solve_proximal)
            _solve_proximal(*arrays, index, max_outer, act_tol)
            bad = int(np.count_nonzero(arrays[10]))
    return bad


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
    workers = min(limit or _CORES, _CORES) if B >= parallel_threshold else 1
    arrays = (P, q, G, h, A, b, z, lam, nu, act, status, detail)
    bad = solve_into(arrays, max_outer, act_tol, workers)
    return z, lam, nu, act, status, detail, bad


def _solve_threads(workers: int, arrays: tuple, act_tol: float) -> None:
    """:func:`_solve_range` on ``CHUNKS`` slices of the batch (axis 0) in ``workers`` threads:
    the kernel releases the GIL, and each problem is solved by the same machine code as in a
    serial batch, so the answers are the serial ones bit for bit."""
    B = arrays[0].shape[0]
    size = (B + CHUNKS - 1) // CHUNKS
    pool = _pool(workers)
    futures = [
        pool.submit(_solve_range, *(a[lo : lo + size] for a in arrays), act_tol)
        for lo in range(0, B, size)
    ]
    for f in futures:
        f.result()


_POOLS: dict[tuple[int, int], ThreadPoolExecutor] = {}  # (pid, workers): the threads of a process


def _pool(workers: int) -> ThreadPoolExecutor:
    """This process's pool of ``workers`` threads (a forked child makes its own: the parent's
    threads do not exist in it)."""
    key = (os.getpid(), workers)
    if key not in _POOLS:
        _POOLS[key] = ThreadPoolExecutor(workers, thread_name_prefix="rfggd-qp")
    return _POOLS[key]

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
from rfggd_cli.qp._linalg import (
    cholesky,
    copy_matrix,
    copy_vector,
    inverse_transpose_lower,
    symmetric_part,
)
from rfggd_cli.qp._one_variable import solve_1d, verify_1d
from rfggd_cli.qp._polish import polish, verify_optimal
from rfggd_cli.qp.compiling import note_compiling

POLISH_ALWAYS_MAX = 200  # n + p + m up to which the strictly convex path always polishes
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
def _settled_at_once(P, q, G, h, A, b, z, lam, nu, act):
    """Zero λ, ν and the working set; settle a problem that needs no iterations (n = 1
    without equalities: the closed form; data that cannot be solved): (status, detail), or
    (−1, 0) for the iterative paths."""
    n = P.shape[0]
    for i in range(G.shape[0]):
        lam[i] = 0.0
        act[i] = False
    for k in range(A.shape[0]):
        nu[k] = 0.0
    if n == 1 and A.shape[0] == 0:
        st, det = solve_1d(P, q, G, h, z, lam)
        if st == OPTIMAL:
            return verify_1d(P, q, G, h, z, lam)
        return st, det
    return _data_check(P, q, G, h, A, b)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _verdict(P, q, G, h, A, b, z, lam, nu, act, eq_used, st, aside):
    """(status, detail) of the dual method's result ``st``: an optimum polished and verified,
    an infeasibility certified (its certificate passed the Farkas check)."""
    n, p, me = P.shape[0], G.shape[0], A.shape[0]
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
def _proximal_start(H, q, J0):
    """ρ = 1e-4 · max(1, max_i |H_ii|, max_i |q_i|) and J0 = L⁻ᵀ of H + ρI = L Lᵀ; returns
    (whether H + ρI has a sound Cholesky factor, ρ)."""
    n = H.shape[0]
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
        return False, rho
    inverse_transpose_lower(L, J0)
    return True, rho


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _proximal_verdict(P, q, G, h, A, b, z, lam, nu, act, eq_used, aside, zk, work):
    """After an optimal subproblem at z: (status, detail) if the iteration ends here (the
    polished point or the iterate verifies, a recession direction of descent, a step below
    1e-13·‖z‖), else (−1, 0) with z_k ← z. ``work`` = (z, λ, ν kept across the polish, d)."""
    n = z.shape[0]
    zc, lc, nc, d = work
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
    return -1, 0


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
    """Serial batch; returns the number of problems not solved to ``optimal``.

    A problem with a strictly convex P (its Cholesky factor P = L Lᵀ has a sound pivot) is
    solved by Goldfarb–Idnani on J = L⁻ᵀ, polished and verified; one whose P is only PSD, or
    whose dual method does not converge (an ill-conditioned H can defeat it: iterates of 1e10
    that cancel), is left ``PROXIMAL`` for :func:`_solve_proximal` (its verdict "not
    converged" would be this path's, D_NOT_CONVERGED, so it is the answer either way). The
    path is written out here rather than in a function per problem: numba relinks and
    re-optimises everything beneath each level of calls, 2.3 s per level here
    (:mod:`rfggd_cli.qp.compiling`)."""
    bad = 0
    n, p, me = P.shape[1], G.shape[1], A.shape[1]
    for k in range(P.shape[0]):
        Pk, qk, Gk, hk, Ak, bk = P[k], q[k], G[k], h[k], A[k], b[k]
        zk, lk, nk, ak = z[k], lam[k], nu[k], act[k]
        st, det = _settled_at_once(Pk, qk, Gk, hk, Ak, bk, zk, lk, nk, ak)
        if st < 0:
            st, det = PROXIMAL, D_NOT_CONVERGED
            H = np.empty((n, n))
            L = np.zeros((n, n))
            symmetric_part(Pk, H)
            if cholesky(H, L):
                J = np.empty((n, n))
                y, ynu = np.empty(p), np.empty(me)
                eq_used = np.zeros(me, dtype=np.bool_)
                inverse_transpose_lower(L, J)
                dual, aside = dual_active_set(J, qk, Gk, hk, Ak, bk, zk, lk, nk, ak, eq_used, y,
                                              ynu, 10 * (n + p + me) + 50)  # fmt: skip
                st, det = _verdict(Pk, qk, Gk, hk, Ak, bk, zk, lk, nk, ak, eq_used, dual, aside)
                if st == NOT_CONVERGED:
                    st, det = PROXIMAL, D_NOT_CONVERGED
        status[k], detail[k] = st, det
        if st != PROXIMAL:
            _mark(st, zk, lk, nk, ak, act_tol)
        if st != OPTIMAL:
            bad += 1
    return bad


@njit(cache=True, nogil=True)
def _solve_proximal(P, q, G, h, A, b, z, lam, nu, act, status, detail, index, max_outer,
                    act_tol):  # fmt: skip
    """The problems ``index`` of a batch (left ``PROXIMAL`` by :func:`_solve_range`) by the
    proximal-point method on H = sym(P): z_{j+1} = argmin ½zᵀPz + qᵀz + (ρ/2)‖z − z_j‖² on
    the constraints, each subproblem (on H + ρI) by Goldfarb–Idnani, at most ``max_outer``
    steps. Written out in one function for the reason :func:`_solve_range` gives."""
    n, p, me = P.shape[1], G.shape[1], A.shape[1]
    H = np.empty((n, n))
    for k in index:
        Pk, qk, Gk, hk, Ak, bk = P[k], q[k], G[k], h[k], A[k], b[k]
        zk, lk, nk, ak = z[k], lam[k], nu[k], act[k]
        symmetric_part(Pk, H)
        y, ynu = np.empty(p), np.empty(me)
        eq_used = np.zeros(me, dtype=np.bool_)
        J0, J = np.empty((n, n)), np.empty((n, n))
        st, det = NOT_CONVERGED, D_NOT_CONVERGED
        ok, rho = _proximal_start(H, qk, J0)
        z_prox, c = np.zeros(n), np.empty(n)
        work = (np.empty(n), np.empty(p), np.empty(me), np.empty(n))
        for _ in range(max_outer if ok else 0):
            for j in range(n):
                c[j] = qk[j] - rho * z_prox[j]
            copy_matrix(J0, J)
            dual, aside = dual_active_set(J, c, Gk, hk, Ak, bk, zk, lk, nk, ak, eq_used, y, ynu,
                                          10 * (n + p + me) + 50)  # fmt: skip
            if dual != OPTIMAL:
                st, det = dual, D_CERTIFIED if dual == INFEASIBLE else D_NOT_CONVERGED
                break
            verdict, vdet = _proximal_verdict(Pk, qk, Gk, hk, Ak, bk, zk, lk, nk, ak, eq_used,
                                              aside, z_prox, work)  # fmt: skip
            if verdict >= 0:
                st, det = verdict, vdet
                break
        status[k], detail[k] = st, det
        _mark(st, zk, lk, nk, ak, act_tol)


def solve_into(arrays: tuple, max_outer: int, act_tol: float, workers: int = 1) -> int:
    """Solve the batch ``arrays`` = (P, q, G, h, A, b, z, λ, ν, act, status, detail) in place
    (:func:`solve_batch`), in ``workers`` threads; returns the number not ``optimal``."""
    note_compiling(_solve_range)
    if workers > 1:
        _solve_threads(workers, arrays, act_tol)
        bad = int(np.count_nonzero(arrays[10]))
    else:
        bad = _solve_range(*arrays, act_tol)
    return proximal_pass(arrays, max_outer, act_tol) if bad else 0


def proximal_pass(arrays: tuple, max_outer: int, act_tol: float) -> int:
    """After :func:`_solve_range` left some problems of ``arrays`` not ``optimal``: those left
    ``PROXIMAL`` by :func:`_solve_proximal`; returns the number still not ``optimal``."""
    status = arrays[10]
    index = np.flatnonzero(status == PROXIMAL)
    if index.size:
        note_compiling(_solve_proximal)
        _solve_proximal(*arrays, index, max_outer, act_tol)
    return int(np.count_nonzero(status))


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
    """:func:`_solve_range` on ``workers`` slices of the batch (axis 0) at once, the first in
    the calling thread, the others on the pool's threads: the kernel releases the GIL, and each
    problem is solved by the same machine code as in a serial batch, so the answers are the
    serial ones bit for bit."""
    B = arrays[0].shape[0]
    size = (B + workers - 1) // workers
    pool = _pool(workers - 1)
    futures = [
        pool.submit(_solve_range, *(a[lo : lo + size] for a in arrays), act_tol)
        for lo in range(size, B, size)
    ]
    _solve_range(*(a[:size] for a in arrays), act_tol)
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

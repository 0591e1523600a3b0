r"""Dual active-set method of Goldfarb & Idnani (1983) with equality constraints (numba).

Solves   min_x ½ xᵀHx + cᵀx   s.t.   A x = b,   G x ≤ h,     H = L Lᵀ ≻ 0,

for one problem. The working set W holds the normals n_a of the constraints held at equality
(the equalities first, then inequalities as they are added), N = [n_a]. Instead of forming
(NᵀH⁻¹N)⁻¹ it keeps the factorisation of Goldfarb & Idnani (and of quadprog):

    L⁻¹ N = Q [R; 0],   J = L⁻ᵀ Q = [J₁ J₂]   (J₁: the first |W| columns),

so that for a constraint normal n_p with d = Jᵀ n_p the primal step direction is z = J₂ d₂
(z = (H⁻¹ − H⁻¹N(NᵀH⁻¹N)⁻¹NᵀH⁻¹) n_p) and the dual step direction is r = R⁻¹ d₁
(r = (NᵀH⁻¹N)⁻¹NᵀH⁻¹ n_p). Adding a constraint appends d₁ and ‖d₂‖ to R after Givens rotations
of J₂; dropping one deletes a column of R and restores its triangle with Givens rotations of J₁.
Every step costs O(n²) and never squares a condition number (the earlier kernel solved the
normal equations NᵀH⁻¹N, which fails on ill-conditioned H).

Algorithm (≤ form): start at x = −H⁻¹c. Add every equality a_kᵀx = b_k, oriented so that it is
"violated" (s_k a_kᵀx ≥ s_k b_k), with a full step; an equality whose normal lies in the span of
the working set is redundant when it already holds (|a_kᵀx − b_k| within the
feasibility tolerance) and inconsistent otherwise. Then repeatedly take the most violated
inequality p and step x ← x − t z, λ_W ← λ_W − t r, λ_p ← λ_p + t with t = min(t₂, t₁): t₂ makes p
hold with equality, t₁ is the first inequality multiplier of W to reach zero (that constraint is
dropped and the step repeated). Equality multipliers are free and never block.

A normal counts as in the span of the working set when
‖d₂‖ ≤ max(1e-12‖d‖, 10³(n+1)·u·‖L⁻¹‖_F‖n_p‖₂) (u the unit roundoff): the second term bounds
the rounding error of d = Jᵀn_p, which grows with ‖L⁻¹‖ ~ √cond(H); without it, the opposite
half of an equality pair on an ill-conditioned H is "added" with a multiplier of 1e16.

Infeasibility: when z = 0 (n_p ∈ span N) and no inequality multiplier blocks (r_a ≤ 0 for all
inequalities of W), then n_p = N r and y = e_p − Σ_a r_a e_a is a Farkas certificate,
y_ineq ≥ 0, Gᵀy + Aᵀν = 0, hᵀy + bᵀν = h_p − n_pᵀx < 0. The certificate is returned, not trusted:
:mod:`rfggd_cli.qp._certify` checks it in float64 before anything is reported infeasible.

Feasibility tolerance of row i at x: ``1e-10 · (1 + |h_i| + Σ_j |G_ij x_j|)`` (same for A, b).
Rows with h_i = +∞ are never violated, so they never enter W: an infinite bound is no constraint.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._certify import FARKAS_RADIUS, farkas_radius
from rfggd_cli.qp._codes import EPS as _U
from rfggd_cli.qp._codes import INFEASIBLE, NOT_CONVERGED, OPTIMAL
from rfggd_cli.qp._linalg import givens

DEPENDENT_TOL = 1e-12  # ‖d₂‖ ≤ DEPENDENT_TOL·‖d‖: the normal lies in the span of the working set


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def row_tol(M, rhs, x, i):
    """Feasibility tolerance of row i of M x ≤ rhs (or = rhs) at x."""
    s = abs(rhs[i])
    for j in range(M.shape[1]):
        s += abs(M[i, j] * x[j])
    return 1e-10 * (1.0 + s)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _directions(J, R, normal, m, d, z, r, jnorm):
    """d = Jᵀ n, z = J₂ d₂, r = R⁻¹ d₁; returns (‖d₂‖, the dependence threshold of ‖d₂‖)."""
    n = J.shape[0]
    nn = 0.0
    for j in range(n):
        nn += normal[j] * normal[j]
    for k in range(n):
        s = 0.0
        for j in range(n):
            s += J[j, k] * normal[j]
        d[k] = s
    d2 = 0.0
    dd = 0.0
    for k in range(n):
        dd += d[k] * d[k]
        if k >= m:
            d2 += d[k] * d[k]
    for i in range(n):
        s = 0.0
        for k in range(m, n):
            s += J[i, k] * d[k]
        z[i] = s
    for a in range(m - 1, -1, -1):
        s = d[a]
        for k in range(a + 1, m):
            s -= R[a, k] * r[k]
        r[a] = s / R[a, a]
    thr = max(DEPENDENT_TOL * np.sqrt(dd), 1e3 * (n + 1) * _U * jnorm * np.sqrt(nn))
    return np.sqrt(d2), thr


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _add(J, R, d, m):
    """Append the constraint of d = Jᵀ n_p to the factorisation (Givens on J₂); m -> m + 1."""
    n = J.shape[0]
    for j in range(n - 1, m, -1):
        c, s, rr = givens(d[j - 1], d[j])
        if s == 0.0:
            continue
        d[j - 1] = rr
        d[j] = 0.0
        for i in range(n):
            a, bb = J[i, j - 1], J[i, j]
            J[i, j - 1] = c * a + s * bb
            J[i, j] = -s * a + c * bb
    for a in range(m + 1):
        R[a, m] = d[a]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _drop(J, R, k, m):
    """Remove working-set position k (of m) from R and rotate J₁ back to triangular form."""
    n = J.shape[0]
    for col in range(k, m - 1):
        for a in range(m):
            R[a, col] = R[a, col + 1]
    for a in range(m):
        R[a, m - 1] = 0.0
    for col in range(k, m - 1):
        c, s, rr = givens(R[col, col], R[col + 1, col])
        if s == 0.0:
            continue
        R[col, col] = rr
        R[col + 1, col] = 0.0
        for jj in range(col + 1, m - 1):
            a, bb = R[col, jj], R[col + 1, jj]
            R[col, jj] = c * a + s * bb
            R[col + 1, jj] = -s * a + c * bb
        for i in range(n):
            a, bb = J[i, col], J[i, col + 1]
            J[i, col] = c * a + s * bb
            J[i, col + 1] = -s * a + c * bb


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _certificate(ws_row, ws_sign, r, m, p_row, p_sign, y, nu, me):
    """y = e_p − Σ_a r_a e_a (signs of oriented equalities folded into ν)."""
    for i in range(y.shape[0]):
        y[i] = 0.0
    for k in range(nu.shape[0]):
        nu[k] = 0.0
    if p_row < me:
        nu[p_row] += p_sign
    else:
        y[p_row - me] += 1.0
    for a in range(m):
        row = ws_row[a]
        if row < me:
            nu[row] -= r[a] * ws_sign[a]
        else:
            y[row - me] -= r[a]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _certified(G, h, A, b, x, y, nu):
    """The Farkas check of :mod:`rfggd_cli.qp._certify` at the iterate x."""
    xn = 0.0
    for j in range(x.shape[0]):
        xn = max(xn, abs(x[j]))
    return farkas_radius(G, h, A, b, y, nu) >= FARKAS_RADIUS * (1.0 + xn)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _unconstrained(J, c, x):
    """x = −J Jᵀ c, the minimiser of ½xᵀHx + cᵀx (H⁻¹ = J Jᵀ); returns ‖J‖_F."""
    n = J.shape[0]
    jnorm = 0.0
    for i in range(n):
        for k in range(n):
            jnorm += J[i, k] * J[i, k]
    jnorm = np.sqrt(jnorm)
    for i in range(n):
        s = 0.0
        for k in range(n):
            t = 0.0
            for j in range(n):
                t += J[j, k] * c[j]
            s -= J[i, k] * t
        x[i] = s
    return jnorm


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _add_equalities(J, R, G, h, A, b, x, u, ws_row, ws_sign, eq_used, work, jnorm, cert):
    """Add each equality to the working set with a full step (oriented towards its residual);
    one implied by those already held is redundant and skipped. Returns (m, the equalities
    that could not be added nor certified, INFEASIBLE or −1); ``work`` = (normal, d, z, r),
    ``cert`` = (y_cert, nu_cert)."""
    n, me = J.shape[0], A.shape[0]
    normal, d, z, r = work
    y_cert, nu_cert = cert
    skipped = 0
    m = np.int64(0)  # not the literal 0: one compiled _directions, _add, _certificate, not two
    for k in range(me):
        v = -b[k]
        for j in range(n):
            v += A[k, j] * x[j]
        sgn = 1.0 if v >= 0.0 else -1.0
        for j in range(n):
            normal[j] = sgn * A[k, j]
        d2, thr = _directions(J, R, normal, m, d, z, r, jnorm)
        if m >= n or d2 <= thr:
            if abs(v) <= row_tol(A, b, x, k):
                continue  # redundant: implied by the equalities already held
            _certificate(ws_row, ws_sign, r, m, k, sgn, y_cert, nu_cert, me)
            if _certified(G, h, A, b, x, y_cert, nu_cert):
                return m, skipped, INFEASIBLE
            skipped += 1
            continue
        t = abs(v) / (d2 * d2)
        for j in range(n):
            x[j] -= t * z[j]
        for a in range(m):
            u[a] -= t * r[a]
        _add(J, R, d, m)
        ws_row[m] = k
        ws_sign[m] = sgn
        u[m] = t
        m += 1
        eq_used[k] = True
    return m, skipped, -1


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _most_violated(G, h, x, act, aside):
    """The inequality violated most beyond its rounding tolerance (not in the working set, not
    set aside), or −1 when none is."""
    n = x.shape[0]
    worst = -1
    wv = 0.0
    for i in range(G.shape[0]):
        if act[i] or aside[i]:
            continue
        v = -h[i]
        for j in range(n):
            v += G[i, j] * x[j]
        tol = row_tol(G, h, x, i)
        if v > tol and v - tol > wv:
            wv = v - tol
            worst = i
    return worst


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _step_lengths(G, h, x, ip, ws_row, r, u, m, me, d2, thr):
    """(t1, the working-set entry that blocks at t1, t2): the dual step t1 after which an
    inequality's multiplier reaches 0, and the primal step t2 that satisfies constraint ip
    (inf when the normal lies in the span of the working set)."""
    n = x.shape[0]
    viol = -h[ip]
    for j in range(n):
        viol += G[ip, j] * x[j]
    t2 = np.inf
    if m < n and d2 > thr:
        t2 = max(viol, 0.0) / (d2 * d2)
    t1 = np.inf
    kblock = -1
    for a in range(m):
        if ws_row[a] >= me and r[a] > 0.0:
            ta = u[a] / r[a]
            if ta < t1:
                t1 = ta
                kblock = a
    return t1, kblock, t2


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _drop_entry(J, R, ws_row, ws_sign, u, act, kblock, m, me):
    """Drop working-set entry ``kblock`` (an inequality); returns the new size."""
    act[ws_row[kblock] - me] = False
    _drop(J, R, kblock, m)
    for a in range(kblock, m - 1):
        ws_row[a] = ws_row[a + 1]
        ws_sign[a] = ws_sign[a + 1]
        u[a] = u[a + 1]
    m -= 1
    u[m] = 0.0
    return m


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _multipliers(ws_row, ws_sign, u, m, me, lam, nu):
    """ν and λ from the working set's multipliers (of the oriented normals)."""
    for a in range(m):
        row = ws_row[a]
        if row < me:
            nu[row] = ws_sign[a] * u[a]
        else:
            lam[row - me] = max(u[a], 0.0)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def dual_active_set(J, c, G, h, A, b, x, lam, nu, act, eq_used, y_cert, nu_cert, max_iter):
    """Goldfarb–Idnani on min ½xᵀHx + cᵀx s.t. Ax = b, Gx ≤ h, with J = L⁻ᵀ on entry.

    J (n, n) is overwritten. Writes x; on OPTIMAL λ (p,), ν (me,), act (p,) = inequalities in
    the working set, eq_used (me,) = equalities in the working set (False: redundant); on
    INFEASIBLE the certificate (y_cert (p,), nu_cert (me,)), which has passed the Farkas check.

    A constraint that cannot be added (its normal lies in the span of the working set) while
    its certificate fails the check is violated by rounding only (e.g. the opposite half of an
    equality written as two inequalities, on an ill-conditioned H): it is set aside and the
    iteration goes on; the caller's KKT check of the final point decides. Returns
    (status, number of constraints set aside).
    """
    n = J.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    jnorm = _unconstrained(J, c, x)
    for i in range(p):
        lam[i] = 0.0
        act[i] = False
    for k in range(me):
        nu[k] = 0.0
        eq_used[k] = False
    R = np.zeros((n, n))
    vec = np.empty((6, n))  # the work vectors in one allocation (rows stay C-contiguous)
    ws_sign = vec[0]  # orientation s of an equality entry (normal s·a_k)
    ws_sign[:] = 1.0
    u = vec[1]  # multipliers of the working set (of the oriented normals)
    u[:] = 0.0
    d = vec[2]
    z = vec[3]
    r = vec[4]
    normal = vec[5]
    ws_row = np.empty(n, dtype=np.int64)  # row of each working-set entry: k < me equality k
    aside = np.zeros(p, dtype=np.bool_)  # inequalities set aside (see the docstring)
    m, skipped, status = _add_equalities(J, R, G, h, A, b, x, u, ws_row, ws_sign, eq_used,
                                         (normal, d, z, r), jnorm, (y_cert, nu_cert))  # fmt: skip
    if status == INFEASIBLE:
        return INFEASIBLE, skipped
    for _ in range(max_iter):
        ip = _most_violated(G, h, x, act, aside)
        if ip < 0:
            _multipliers(ws_row, ws_sign, u, m, me, lam, nu)
            return OPTIMAL, skipped
        for j in range(n):
            normal[j] = G[ip, j]
        u_p = 0.0
        while True:
            d2, thr = _directions(J, R, normal, m, d, z, r, jnorm)
            t1, kblock, t2 = _step_lengths(G, h, x, ip, ws_row, r, u, m, me, d2, thr)
            if t1 == np.inf and t2 == np.inf:
                _certificate(ws_row, ws_sign, r, m, me + ip, 1.0, y_cert, nu_cert, me)
                if _certified(G, h, A, b, x, y_cert, nu_cert):
                    return INFEASIBLE, skipped
                aside[ip] = True
                skipped += 1
                break
            t = min(t1, t2)
            if t2 < np.inf:
                for j in range(n):
                    x[j] -= t * z[j]
            for a in range(m):
                u[a] -= t * r[a]
            u_p += t
            if t2 <= t1:
                _add(J, R, d, m)
                ws_row[m] = me + ip
                ws_sign[m] = 1.0
                u[m] = u_p
                m += 1
                act[ip] = True
                break
            m = _drop_entry(J, R, ws_row, ws_sign, u, act, kblock, m, me)  # and retry ip
    return NOT_CONVERGED, skipped

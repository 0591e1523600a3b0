r"""Checks that every answer of the fast kernel must pass before it is reported (numba).

Problem: min ½zᵀPz + qᵀz s.t. G z ≤ h, A z = b (rows with h_i = +∞ are no constraint).

**Optimal** — KKT residual (:func:`kkt_residual`) at most ``KKT_TOL = 1e-9``
(:mod:`rfggd_cli.qp.status`). It is the largest of four relative residuals of (z, λ, ν):

* stationarity ‖Pz + q + Gᵀλ + Aᵀν‖∞ / (1 + max(‖Pz‖∞, ‖q‖∞, ‖Gᵀλ‖∞, ‖Aᵀν‖∞)), with P
  read as its symmetric part ½(P + Pᵀ) (the objective only sees that part);
* primal, per row: (G_i z − h_i)₊ and |A_k z − b_k| over 1 + |h_i| + Σ_j |G_ij z_j|;
* dual: λ ≥ 0 is exact (multipliers are clipped at 0 and must be finite);
* complementarity, per row: λ_i |h_i − G_i z| / ((1 + ‖λ‖∞)(1 + |h_i| + Σ_j |G_ij z_j|)).

1e-9 is what the active-set answers meet with a margin of 10³–10⁶ (they are exact solutions of
the KKT system on the active set, so the residual is rounding: 1e-15–1e-12); the peers test to
the same order (proxsuite's dense tests assert primal and dual residuals ≤ 1e-9).

**Infeasible** — a Farkas certificate (y ≥ 0, ν) with Gᵀy + Aᵀν ≈ 0 and hᵀy + bᵀν < 0 is checked
in float64 by :func:`farkas_radius`: for every z, yᵀ(Gz − h) + νᵀ(Az − b) = cᵀz + g with
c = Gᵀy + Aᵀν and g = −(hᵀy + bᵀν); a feasible z makes the left side ≤ 0, so |cᵀz| ≥ g, which
is impossible for ‖z‖∞ < R = (g − e_g) / (‖c‖₁ + ‖e_c‖₁), where e_c, e_g bound the rounding
error of evaluating c and g (γ = (n + p + m + 2)·2.2e-16 times the sums of absolute values).
The certificate proves that no feasible point lies within the ∞-ball of radius R. It is accepted
when ``R ≥ FARKAS_RADIUS · (1 + ‖x‖∞)`` with ``FARKAS_RADIUS = 1e6`` and x the kernel's last
iterate (the minimiser over the working set, whose size is the scale of the problem's solution).
Exact certificates of well-posed infeasible problems have R ~ 1e10–1e16; a feasible problem can
never pass (R ≤ ‖z_f‖∞ for any feasible z_f), which is what makes a wrong ``infeasible``
impossible unless every feasible point is 10⁶ times further out than the working-set minimiser.

**Unbounded** — a recession direction d of descent, checked by :func:`is_recession_descent`:
‖Pd‖∞, (Gd)₊ and |Ad| at most 1e-9·(1 + max|entries|)·‖d‖∞ and qᵀd < −1e-9·(1 + ‖q‖∞)·‖d‖∞, at a
feasible iterate (the kernel only reports it from a primal-feasible point).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._codes import EPS as _U

FARKAS_RADIUS = 1e6


@njit(cache=True)
def kkt_residual(P, q, G, h, A, b, z, lam, nu):
    """Largest relative KKT residual of (z, λ, ν) (module docstring); inf if not finite."""
    n = z.shape[0]
    p = G.shape[0]
    me = A.shape[0]
    for j in range(n):
        if not np.isfinite(z[j]):
            return np.inf
    lmax = 0.0
    for i in range(p):
        if not np.isfinite(lam[i]) or lam[i] < 0.0:
            return np.inf
        lmax = max(lmax, lam[i])
    for k in range(me):
        if not np.isfinite(nu[k]):
            return np.inf
    res = 0.0
    # stationarity
    big = 0.0
    stat = 0.0
    for j in range(n):
        pz = 0.0
        for k in range(n):
            pz += 0.5 * (P[j, k] + P[k, j]) * z[k]
        gl = 0.0
        for i in range(p):
            if lam[i] != 0.0:
                gl += G[i, j] * lam[i]
        an = 0.0
        for k in range(me):
            an += A[k, j] * nu[k]
        big = max(big, abs(pz), abs(q[j]), abs(gl), abs(an))
        stat = max(stat, abs(pz + q[j] + gl + an))
    res = max(res, stat / (1.0 + big))
    for i in range(p):
        if h[i] == np.inf:
            continue
        gz = 0.0
        sc = abs(h[i])
        for j in range(n):
            gz += G[i, j] * z[j]
            sc += abs(G[i, j] * z[j])
        slack = h[i] - gz
        res = max(res, max(-slack, 0.0) / (1.0 + sc))
        res = max(res, lam[i] * abs(slack) / ((1.0 + lmax) * (1.0 + sc)))
    for k in range(me):
        az = 0.0
        sc = abs(b[k])
        for j in range(n):
            az += A[k, j] * z[j]
            sc += abs(A[k, j] * z[j])
        res = max(res, abs(az - b[k]) / (1.0 + sc))
    return res


@njit(cache=True)
def farkas_radius(G, h, A, b, y, nu):
    """Radius R of the ∞-ball proven free of feasible points by (y, ν); 0 if it proves nothing.

    y (p,) is clipped at 0 (entries below −1e-12·max|y| invalidate it); rows with h = +∞ must
    carry y = 0.
    """
    n = G.shape[1]
    p = G.shape[0]
    me = A.shape[0]
    scale = 0.0
    for i in range(p):
        scale = max(scale, abs(y[i]))
    for k in range(me):
        scale = max(scale, abs(nu[k]))
    if scale == 0.0 or not np.isfinite(scale):
        return 0.0
    yy = np.empty(p)
    for i in range(p):
        v = y[i] / scale
        if v < 0.0:
            if v < -1e-12:
                return 0.0
            v = 0.0
        if v > 0.0 and h[i] == np.inf:
            return 0.0
        yy[i] = v
    gamma = (n + p + me + 2) * _U
    c1 = 0.0
    ec1 = 0.0
    for j in range(n):
        c = 0.0
        e = 0.0
        for i in range(p):
            if yy[i] != 0.0:
                c += G[i, j] * yy[i]
                e += abs(G[i, j]) * yy[i]
        for k in range(me):
            w = nu[k] / scale
            c += A[k, j] * w
            e += abs(A[k, j] * w)
        c1 += abs(c)
        ec1 += gamma * e
    g = 0.0
    eg = 0.0
    for i in range(p):
        if yy[i] != 0.0:
            g -= h[i] * yy[i]
            eg += abs(h[i]) * yy[i]
    for k in range(me):
        w = nu[k] / scale
        g -= b[k] * w
        eg += abs(b[k] * w)
    g -= gamma * eg
    if not g > 0.0:
        return 0.0
    den = c1 + ec1
    if den == 0.0:
        return np.inf
    return g / den


@njit(cache=True)
def is_recession_descent(P, q, G, h, A, d):
    """Certificate of unboundedness: Pd = 0, Gd ≤ 0, Ad = 0, qᵀd < 0 (relative tolerances)."""
    n = P.shape[0]
    dn = 0.0
    for j in range(n):
        dn = max(dn, abs(d[j]))
    if dn == 0.0 or not np.isfinite(dn):
        return False
    pmax = 0.0
    for i in range(n):
        for j in range(n):
            pmax = max(pmax, abs(P[i, j]))
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += 0.5 * (P[i, j] + P[j, i]) * d[j]
        if abs(s) > 1e-9 * (1.0 + pmax) * dn:
            return False
    for i in range(G.shape[0]):
        if h[i] == np.inf:
            continue
        s = 0.0
        gmax = 0.0
        for j in range(n):
            s += G[i, j] * d[j]
            gmax = max(gmax, abs(G[i, j]))
        if s > 1e-9 * (1.0 + gmax) * dn:
            return False
    for k in range(A.shape[0]):
        s = 0.0
        amax = 0.0
        for j in range(n):
            s += A[k, j] * d[j]
            amax = max(amax, abs(A[k, j]))
        if abs(s) > 1e-9 * (1.0 + amax) * dn:
            return False
    s = 0.0
    qmax = 0.0
    for j in range(n):
        s += q[j] * d[j]
        qmax = max(qmax, abs(q[j]))
    return s < -1e-9 * (1.0 + qmax) * dn

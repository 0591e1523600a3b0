r"""One variable without equalities (the car's LP) in closed form, compiled: solve and verify.

The feasible set is an interval [lo, hi]: minimise ½Pz² + qz over it. The infeasibility test
lo > hi + 1e-10·(1 + |lo| + |hi|) is itself the certificate y = e_lo/|g_lo| + e_hi/g_hi
(Gᵀy = 0, hᵀy = hi − lo < 0): the bounds h_i/g_i carry a relative rounding error of one ulp, far
inside the 1e-10 margin, so the test is exact. :mod:`rfggd_cli.qp._closed_form` computes the
same answers with NumPy, bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rfggd_cli.qp._codes import (
    D_CERTIFIED,
    D_KKT,
    D_NEG_INF,
    D_NONFINITE,
    D_SOLVED,
    INFEASIBLE,
    NOT_CONVERGED,
    OPTIMAL,
    UNBOUNDED,
)
from rfggd_cli.qp.status import KKT_TOL


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def solve_1d(P, q, G, h, z, lam):
    """n = 1 in closed form: the feasible set is an interval [lo, hi] (the car's LP).

    Minimise ½Pz² + qz over it; the binding constraint carries λ = −(Pz + q)/g (one constraint
    per side, the first of the tightest, so the multipliers are a basis as in the general path).
    The data check (``_kernels._data_check``) is done in the same pass over the rows. Returns
    (status, detail); ``optimal`` still has to pass ``verify_1d``.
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


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def verify_1d(P, q, G, h, z, lam):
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


__all__ = ["solve_1d", "verify_1d"]

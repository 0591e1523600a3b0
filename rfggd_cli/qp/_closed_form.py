r"""One variable, no equalities: the QP in closed form, a whole batch at once in NumPy.

    min_z ½ a z² + q z   s.t.   g_i z ≤ h_i  (i = 1 … p),   a = ½(P + Pᵀ) ≥ 0,  z ∈ ℝ.

The feasible set is the interval [lo, hi], lo = max over g_i < 0 of h_i/g_i, hi = min over
g_i > 0 of h_i/g_i (the car's QP has this shape). This module computes, with NumPy's
elementwise IEEE arithmetic in the same order of operations, exactly what the compiled kernel
computes for such a problem (``_one_variable.solve_1d``, ``_one_variable.verify_1d``,
``_kernels._mark``), bit for bit, so that the answers do not depend on which one ran
(``tests/qp/test_closed_form.py``). It needs no numba: a process whose QPs all have this shape
(``rfggd run configs/car.yaml``) never imports or initialises it.

Per problem, in the kernel's order of precedence:

* ``failed``/``NONFINITE``: a or q not finite, or a row with g_i not finite or h_i NaN;
* ``infeasible``/``NEG_INF_BOUND``: a row with h_i = −∞;
* ``infeasible``/``CERTIFIED``: a row 0 ≤ h_i with h_i < −1e-10 (1 + |h_i|), or
  lo > hi + 1e-10 (1 + |lo| + |hi|) (the test is its own Farkas certificate);
* the minimiser of the objective clipped to [lo, hi] (a = 0: the end that q points to);
  ``unbounded``/``CERTIFIED`` when that end is infinite;
* the multiplier of the binding bound, the first of the tightest rows on that side:
  λ = −(a z + q)/g_i when the objective pushes against it;
* ``optimal`` only if the KKT residual of ``_certify`` is at most KKT_TOL, else
  ``failed``/``KKT_RESIDUAL`` (the caller re-solves it with Clarabel); not optimal: z, λ NaN;
* the active set used for derivatives: λ_i > act_tol · max(1, max λ).
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.qp.status import KKT_TOL, QPDetail, QPStatus

_FAILED, _OPTIMAL = np.int8(QPStatus.FAILED), np.int8(QPStatus.OPTIMAL)


def solve_batch(
    P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, *, act_tol: float = 1e-9
) -> tuple[np.ndarray, ...]:
    """Solve (B,1,1), (B,1), (B,p,1), (B,p) float64 arrays; returns what
    ``_kernels.solve_batch`` returns: z (B,1), λ (B,p), ν (B,0), act (B,p) bool, status (B,)
    int8, detail (B,) int8 and the number of problems not ``optimal``."""
    B, p = h.shape
    g, a0, q0 = G[:, :, 0], P[:, 0, 0], q[:, 0]
    with np.errstate(all="ignore"):  # h/g on rows that are not used, inf − inf, 0 · inf
        a = 0.5 * (a0 + a0)
        nonfinite = ~(np.isfinite(a) & np.isfinite(q0))
        nonfinite |= (~np.isfinite(g) | np.isnan(h)).any(axis=1)
        neg_inf = (h == -np.inf).any(axis=1)
        bound = h / g
        upper = np.where(g > 0.0, bound, np.inf)
        lower = np.where(g < 0.0, bound, -np.inf)
        ihi, ilo = upper.argmin(axis=1), lower.argmax(axis=1)  # the first of the tightest
        rows = np.arange(B)
        hi, lo = upper[rows, ihi], lower[rows, ilo]
        ihi, ilo = np.where(hi < np.inf, ihi, -1), np.where(lo > -np.inf, ilo, -1)
        zero_violated = ((g == 0.0) & (h < -1e-10 * (1.0 + np.abs(h)))).any(axis=1)
        crossed = lo > hi + 1e-10 * (1.0 + np.abs(lo) + np.abs(hi))

        zc = np.where(q0 > 0.0, -np.inf, np.where(q0 < 0.0, np.inf, 0.0))
        flat = (a <= 0.0) & (q0 == 0.0)  # a = 0, q = 0: any point; the kernel's choice
        zc = np.where(flat, np.where(lo > -np.inf, lo, np.where(hi < np.inf, hi, 0.0)), zc)
        zc = np.where(a > 0.0, -q0 / a, zc)
        at_lo, at_hi = zc <= lo, ~(zc <= lo) & (zc >= hi)
        unbounded = (at_lo & (lo == -np.inf)) | (at_hi & (hi == np.inf))
        z = np.where(at_lo, lo, np.where(at_hi, hi, zc))

        grad = a * z + q0
        lam = np.zeros((B, p))
        push_hi = (grad < 0.0) & (ihi >= 0) & (z == hi)
        push_lo = ~push_hi & (grad > 0.0) & (ilo >= 0) & (z == lo)
        k = np.flatnonzero(push_hi)
        lam[k, ihi[k]] = -grad[k] / g[k, ihi[k]]
        k = np.flatnonzero(push_lo)
        lam[k, ilo[k]] = -grad[k] / g[k, ilo[k]]

        status = np.full(B, _OPTIMAL, dtype=np.int8)
        detail = np.full(B, np.int8(QPDetail.SOLVED), dtype=np.int8)
        for mask, st, det in (  # the kernel's precedence: later assignments win
            (unbounded, QPStatus.UNBOUNDED, QPDetail.CERTIFIED),
            (zero_violated | crossed, QPStatus.INFEASIBLE, QPDetail.CERTIFIED),
            (neg_inf, QPStatus.INFEASIBLE, QPDetail.NEG_INF_BOUND),
            (nonfinite, QPStatus.FAILED, QPDetail.NONFINITE),
        ):
            status[mask], detail[mask] = st, det
        solved = status == _OPTIMAL
        kkt_failed = solved & ~(_kkt_residual(a0, q0, g, h, z, lam) <= KKT_TOL)
        status[kkt_failed], detail[kkt_failed] = _FAILED, QPDetail.KKT_RESIDUAL

    optimal = status == _OPTIMAL
    z = np.where(optimal, z, np.nan)[:, None]
    lam = np.where(optimal[:, None], lam, np.nan)
    lmax = np.fmax.reduce(np.where(optimal[:, None], lam, 0.0), axis=1, initial=1.0)
    act = optimal[:, None] & (lam > act_tol * lmax[:, None])
    return z, lam, np.empty((B, 0)), act, status, detail, int(B - np.count_nonzero(optimal))


def _kkt_residual(a, q, g, h, z, lam) -> np.ndarray:
    """The kernel's one-pass KKT residual of the 1-D closed form (``_one_variable.verify_1d``, with
    a = P₀₀ unsymmetrised as there): stationarity |a z + q + Σ g_i λ_i| / (1 + max term),
    primal infeasibility and complementarity per finite row, scaled by 1 + |h_i| + |g_i z|.
    Its maxima are the kernel's ``max``, which never lets a NaN term replace the running
    maximum: ``np.fmax`` (so data that overflows, P ~ 1e308, passes as it does there)."""
    az = a * z
    stat = az + q
    big = np.fmax(np.abs(az), np.abs(q))
    lmax = np.fmax.reduce(lam, axis=1, initial=0.0)
    gl = g * lam
    nonzero = lam != 0.0
    # at most one λ_i is nonzero per problem, so the kernel's running sum is this one addition
    stat = stat + np.where(nonzero, gl, 0.0).sum(axis=1)
    big = np.fmax(big, np.fmax.reduce(np.where(nonzero, np.abs(gl), 0.0), axis=1, initial=0.0))
    gz = g * z[:, None]
    sc = 1.0 + np.abs(h) + np.abs(gz)
    slack = h - gz
    finite = h != np.inf
    primal = np.where(finite, np.fmax(-slack, 0.0) / sc, 0.0)
    complementary = np.where(finite, lam * np.abs(slack) / ((1.0 + lmax[:, None]) * sc), 0.0)
    res = np.fmax.reduce(np.fmax(primal, complementary), axis=1, initial=0.0)
    return np.fmax(res, np.abs(stat) / (1.0 + big))


__all__ = ["solve_batch"]

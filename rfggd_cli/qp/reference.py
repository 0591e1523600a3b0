r"""Reference backend: one problem solved by Clarabel (interior point, any size), called directly.

    min ½zᵀPz + qᵀz   s.t.   A z = b  (Clarabel's zero cone),   G z ≤ h  (nonnegative cone).

Rows with h_i = +∞ are dropped before the call (no constraint; λ_i = 0). Used to cross-check the
fast path, as its fallback, and for problems above the dense kernel's size threshold.
Tolerances are tightened (1e-10) so that agreement to 1e-7 with the fast path is meaningful.

Returned as Clarabel reports it, with the raw status name; the verification of what it
returns (KKT residuals, certificates) is :mod:`rfggd_cli.qp.batch`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from rfggd_cli.qp.status import QPStatus

_TOL = 1e-10


def clarabel_settings() -> clarabel.DefaultSettings:
    """Clarabel's settings for every reference solve (QPs here, SOCPs in rfggd_cli.socp)."""
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = _TOL
    s.tol_gap_rel = _TOL
    s.tol_feas = _TOL
    s.tol_ktratio = 1e-8
    s.tol_infeas_abs = 1e-10
    s.tol_infeas_rel = 1e-10
    s.max_iter = 400
    return s


@dataclass(frozen=True)
class ClarabelResult:
    """z (n,), λ (p,) ≥ 0, ν (m,) — or, when infeasible / unbounded, the certificate Clarabel
    returned in their place (λ, ν: a Farkas ray; z: a recession direction). ``raw``: Clarabel's
    status name."""

    status: QPStatus
    z: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    raw: str


def solve_one_clarabel(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
) -> ClarabelResult:
    """Solve one problem; P (n,n), q (n,), G (p,n), h (p,), A (m,n), b (m,)."""
    n, p = q.shape[0], h.shape[0]
    A = np.zeros((0, n)) if A is None else A
    b = np.zeros(0) if b is None else b
    me = b.shape[0]
    keep = np.flatnonzero(h != np.inf)
    Gk, hk = G[keep], h[keep]
    Ps = sp.csc_matrix(np.triu(0.5 * (P + P.T)))
    M = sp.csc_matrix(np.vstack([A, Gk])) if me + keep.size else sp.csc_matrix((0, n))
    cones = []
    if me:
        cones.append(clarabel.ZeroConeT(me))
    if keep.size:
        cones.append(clarabel.NonnegativeConeT(keep.size))
    rhs = np.concatenate([b, hk])
    solver = clarabel.DefaultSolver(Ps, q.copy(), M, rhs, cones, clarabel_settings())
    sol = solver.solve()
    S = clarabel.SolverStatus
    st = sol.status
    x = np.asarray(sol.x, dtype=float)
    dual = np.asarray(sol.z, dtype=float)
    lam = np.zeros(p)
    lam[keep] = dual[me:]
    nu = dual[:me].copy()
    if st in (S.Solved, S.AlmostSolved):
        status = QPStatus.OPTIMAL
        lam = np.maximum(lam, 0.0)
    elif st in (S.PrimalInfeasible, S.AlmostPrimalInfeasible):
        status = QPStatus.INFEASIBLE
    elif st in (S.DualInfeasible, S.AlmostDualInfeasible):
        status = QPStatus.UNBOUNDED
    else:
        status = QPStatus.FAILED
    return ClarabelResult(status, x, lam, nu, str(st).split(".")[-1])

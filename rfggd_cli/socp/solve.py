r"""One second-order-cone program solved by Clarabel, its answer checked.

    min ½zᵀPz + qᵀz   s.t.   A z + s = b,   s ∈ K   (:class:`~rfggd_cli.socp.problem.SOCP`)

Tolerances are tightened (1e-10): the QP layer's reference settings
(:func:`rfggd_cli.qp.reference.clarabel_settings`). What comes back is
checked rather than trusted: an optimal answer by its KKT residuals (stationarity
Pz + q + Aᵀy = 0, primal A z + s = b, s, y ∈ K, complementarity s ∘ y = 0), an infeasible one by
its Farkas certificate: y ∈ K with Aᵀy = 0 and bᵀy < 0 (then no z has b − A z ∈ K, since
0 ≤ yᵀ(b − A z) = bᵀy < 0 would follow). The certificate is scaled to bᵀy = −1.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from rfggd_cli.qp.reference import clarabel_settings
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp.cones import violation
from rfggd_cli.socp.kkt import kkt_equations, kkt_matrix, kkt_residual, solve_linear
from rfggd_cli.socp.problem import SOCP

_CHECK = 1e-7  # relative residual an answer must meet to be reported as it is


@dataclass(frozen=True)
class SOCPSolution:
    """``status``; at OPTIMAL z (n,), s (m,), y (m,) the primal, slack and dual; at INFEASIBLE
    z, s are NaN and y is the certificate (bᵀy = −1). ``residual``: the largest relative KKT
    (or certificate) residual, ``certified``: it is below 1e-7. ``raw``: Clarabel's status."""

    status: QPStatus
    z: np.ndarray
    s: np.ndarray
    y: np.ndarray
    residual: float
    certified: bool
    raw: str


def certificate_residual(prob: SOCP, y: np.ndarray) -> float:
    """For y scaled to bᵀy = −1: the largest of ‖Aᵀy‖∞ and y's distance outside K, relative to
    the size of y (∞ unless bᵀy < 0)."""
    by = float(prob.b @ y)
    if not by < 0.0:
        return float("inf")
    y = y / -by
    size = 1.0 + np.abs(y).max(initial=0.0) * (1.0 + np.abs(prob.A).max(initial=0.0))
    return float(max(np.abs(prob.A.T @ y).max(initial=0.0), violation(y, prob.dims)) / size)


def solve_socp(prob: SOCP) -> SOCPSolution:
    """Solve ``prob`` with Clarabel; OPTIMAL, INFEASIBLE (certificate), UNBOUNDED or FAILED."""
    n, m = prob.n, prob.dims.size
    if not (np.isfinite(prob.P).all() and np.isfinite(prob.q).all()):
        return _failed(n, m, "nonfinite")
    if not (np.isfinite(prob.A).all() and np.isfinite(prob.b).all()):
        return _failed(n, m, "nonfinite")
    P = _dense_csc(np.triu(0.5 * (prob.P + prob.P.T)))
    solver = clarabel.DefaultSolver(
        P,
        prob.q.copy(),
        _dense_csc(prob.A),
        prob.b.copy(),
        prob.dims.clarabel(),
        clarabel_settings(),
    )
    sol = solver.solve()
    S, st = clarabel.SolverStatus, sol.status
    raw = str(st).split(".")[-1]
    z, s, y = (np.asarray(v, dtype=float) for v in (sol.x, sol.s, sol.z))
    if st in (S.Solved, S.AlmostSolved):
        z, s, y, res = polish(prob, z, s, y)
        return SOCPSolution(QPStatus.OPTIMAL, z, s, y, res, res <= _CHECK, raw)
    if st in (S.PrimalInfeasible, S.AlmostPrimalInfeasible):
        res = certificate_residual(prob, y)
        cert = y / -float(prob.b @ y) if np.isfinite(res) else y
        nan = np.full(n, np.nan)
        return SOCPSolution(
            QPStatus.INFEASIBLE, nan, np.full(m, np.nan), cert, res, res <= _CHECK, raw
        )
    if st in (S.DualInfeasible, S.AlmostDualInfeasible):
        return SOCPSolution(QPStatus.UNBOUNDED, z, s, y, float("nan"), False, raw)
    return _failed(n, m, raw)


def _dense_csc(M: np.ndarray) -> sp.csc_matrix:
    """M (r, c) as a CSC matrix that stores every entry (a controller's few rows are dense;
    building it by hand is several times faster than scipy's conversion, which looks for zeros)."""
    r, c = M.shape
    indptr = (
        np.arange(0, r * c + 1, max(r, 1), dtype=np.int64)[: c + 1]
        if r
        else np.zeros(c + 1, np.int64)
    )
    indices = np.tile(np.arange(r, dtype=np.int64), c)
    return sp.csc_matrix((np.ascontiguousarray(M.T).ravel(), indices, indptr), shape=(r, c))


def polish(
    prob: SOCP, z: np.ndarray, s: np.ndarray, y: np.ndarray, steps: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Newton's method on F(z, y) = 0 (:mod:`rfggd_cli.socp.kkt`) from an interior-point answer;
    each step is kept only if it lowers the KKT residual (cone membership included), so the
    answer returned is never worse than the one given. Returns z, s, y and their residual."""
    best = kkt_residual(prob, z, s, y)
    n = prob.n
    for _ in range(steps):
        if best <= 1e-15:
            break
        d = solve_linear(kkt_matrix(prob, s, y), -kkt_equations(prob, z, y))
        z_new, y_new = z + d[:n], y + d[n:]
        s_new = prob.b - prob.A @ z_new
        res = kkt_residual(prob, z_new, s_new, y_new)
        if not res < best:
            break
        z, s, y, best = z_new, s_new, y_new, res
    return z, s, y, best


def _failed(n: int, m: int, raw: str) -> SOCPSolution:
    nan_n, nan_m = np.full(n, np.nan), np.full(m, np.nan)
    return SOCPSolution(QPStatus.FAILED, nan_n, nan_m, nan_m.copy(), float("nan"), False, raw)

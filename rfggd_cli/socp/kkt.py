r"""The KKT conditions of an SOCP, their residual and their Jacobian.

At a solution (z, s, y) of min ½zᵀPz + qᵀz s.t. A z + s = b, s ∈ K:

    r₁ = P z + q + Aᵀ y = 0,     s = b − A z,     r₂ = s ∘ y = 0,     s, y ∈ K.

As a function of (z, y) alone, F(z, y) = (r₁, r₂) has the Jacobian

    M = [[P, Aᵀ], [−Arw(y) A, Arw(s)]]   ((n + m) × (n + m)),

used twice: by Newton's method to polish an interior-point answer (:mod:`rfggd_cli.socp.solve`;
on a cone where s and y both lie on the boundary an interior point method leaves them a
√(gap) ≈ 1e-6 apart in angle, and z as far off), and by the implicit function theorem for
the derivatives (:mod:`rfggd_cli.socp.derivative`).
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.socp.cones import arrow, jordan, violation
from rfggd_cli.socp.problem import SOCP


def kkt_matrix(prob: SOCP, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """M (n + m, n + m) above, at slack s (m,) and dual y (m,)."""
    n, m = prob.n, prob.dims.size
    M = np.zeros((n + m, n + m))
    M[:n, :n] = 0.5 * (prob.P + prob.P.T)
    M[:n, n:] = prob.A.T
    M[n:, :n] = -arrow(y, prob.dims) @ prob.A
    M[n:, n:] = arrow(s, prob.dims)
    return M


def kkt_equations(prob: SOCP, z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """F(z, y) = (r₁, r₂) (n + m,), with s = b − A z."""
    s = prob.b - prob.A @ z
    r1 = 0.5 * (prob.P + prob.P.T) @ z + prob.q + prob.A.T @ y
    return np.concatenate([r1, jordan(s, y, prob.dims)])


def kkt_residual(prob: SOCP, z: np.ndarray, s: np.ndarray, y: np.ndarray) -> float:
    """The largest relative KKT residual: stationarity |Pz + q + Aᵀy|∞ / (1 + max(|q|∞, |Pz|∞)),
    the primal |Az + s − b|∞ / (1 + max(|b|∞, |Az|∞)), complementarity |s ∘ y|∞ /
    (1 + max(|q|∞, |b|∞)) and how far s and y are outside K. No term is scaled by |y|: on an
    infeasible problem an interior point's y grows without bound, and a residual relative to it
    would vanish while the rows stay violated."""
    P = 0.5 * (prob.P + prob.P.T)
    Pz, Az = P @ z, prob.A @ z
    qmax, bmax = _max_abs(prob.q), _max_abs(prob.b)
    parts = (
        _max_abs(Pz + prob.q + prob.A.T @ y) / (1.0 + max(qmax, _max_abs(Pz))),
        _max_abs(Az + s - prob.b) / (1.0 + max(bmax, _max_abs(Az))),
        _max_abs(jordan(s, y, prob.dims)) / (1.0 + max(qmax, bmax)),
        violation(s, prob.dims) / (1.0 + _max_abs(s)),
        violation(y, prob.dims) / (1.0 + _max_abs(y)),
    )
    return float(max(parts))


def _max_abs(v: np.ndarray) -> float:
    return float(np.abs(v).max(initial=0.0))


def solve_linear(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """M⁻¹ rhs; at a singular M (a degenerate solution) the least-squares solution."""
    try:
        out = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        out = None
    if out is None or not np.isfinite(out).all():
        out = np.linalg.lstsq(M, rhs, rcond=None)[0]
    return out

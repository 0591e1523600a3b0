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
    """The largest of the residuals of stationarity, A z + s = b, complementarity and cone
    membership of s and y, relative to (1 + the largest |q|, |b|)(1 + the largest |z|, |y|)."""
    scale = 1.0 + max(np.abs(prob.q).max(initial=0.0), np.abs(prob.b).max(initial=0.0))
    scale *= 1.0 + max(np.abs(z).max(initial=0.0), np.abs(y).max(initial=0.0))
    parts = (
        np.abs(0.5 * (prob.P + prob.P.T) @ z + prob.q + prob.A.T @ y).max(initial=0.0),
        np.abs(prob.A @ z + s - prob.b).max(initial=0.0),
        np.abs(jordan(s, y, prob.dims)).max(initial=0.0),
        violation(s, prob.dims),
        violation(y, prob.dims),
    )
    return float(max(parts) / scale)


def solve_linear(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """M⁻¹ rhs; at a singular M (a degenerate solution) the least-squares solution."""
    try:
        out = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        out = None
    if out is None or not np.isfinite(out).all():
        out = np.linalg.lstsq(M, rhs, rcond=None)[0]
    return out

r"""Derivatives of an SOCP's solution by implicit differentiation of its KKT conditions.

At a solution (z, s, y) of min ½zᵀPz + qᵀz s.t. A z + s = b, s ∈ K:

    P z + q + Aᵀ y = 0,     A z + s = b,     s ∘ y = 0   (s, y ∈ K).

Differentiating, with ds = db − dA z − A dz eliminated, gives the linear system

    M [dz; dy] = [−(dP z + dq + dAᵀ y);  −Arw(y)(db − dA z)],
    M = [[P, Aᵀ], [−Arw(y) A, Arw(s)]]   ((n + m) × (n + m)),

which is nonsingular at a strictly complementary, regular solution (per cone: s in the
interior and y = 0, s = 0 and y in the interior, or both on the boundary with s₀y₀ > 0). On an
R₊ row it reads A_j dz = db_j − dA_j z where the row is active and dy_j = 0 where it is not:
the QP layer's KKT system (:mod:`rfggd_cli.qp.kkt`) is the special case with no cones.

Forward mode (:func:`socp_jvp`) solves M once per tangent; reverse mode (:func:`socp_vjp`)
solves Mᵀ once per cotangent: with w = M⁻ᵀ [g_z; g_y] = [w₁; w₂] and v = Arw(y) w₂,

    ∂L/∂q = −w₁,   ∂L/∂P = −½(w₁zᵀ + z w₁ᵀ),   ∂L/∂A = v zᵀ − y w₁ᵀ,   ∂L/∂b = −v.

A singular M (a degenerate solution) is solved in the least-squares sense: the minimum-norm
derivative, one of the one-sided ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfggd_cli.socp.cones import ConeDims, arrow
from rfggd_cli.socp.kkt import kkt_matrix, solve_linear
from rfggd_cli.socp.problem import SOCP
from rfggd_cli.socp.solve import SOCPSolution


@dataclass(frozen=True)
class Tangent:
    """dz (n,), ds (m,), dy (m,): the solution's directional derivative."""

    z: np.ndarray
    s: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class Cotangent:
    """∂L/∂P (n, n) symmetric, ∂L/∂q (n,), ∂L/∂A (m, n), ∂L/∂b (m,)."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray


def socp_jvp(
    prob: SOCP,
    sol: SOCPSolution,
    dP: np.ndarray | None = None,
    dq: np.ndarray | None = None,
    dA: np.ndarray | None = None,
    db: np.ndarray | None = None,
) -> Tangent:
    """The derivative of (z, s, y) along (dP, dq, dA, db) (absent parts are zero)."""
    n, m = prob.n, prob.dims.size
    dP = np.zeros((n, n)) if dP is None else 0.5 * (dP + dP.T)
    dq = np.zeros(n) if dq is None else dq
    dA = np.zeros((m, n)) if dA is None else dA
    db = np.zeros(m) if db is None else db
    dbz = db - dA @ sol.z
    rhs = np.concatenate([-(dP @ sol.z + dq + dA.T @ sol.y), -arrow(sol.y, prob.dims) @ dbz])
    d = solve_linear(kkt_matrix(prob, sol.s, sol.y), rhs)
    dz, dy = d[:n], d[n:]
    return Tangent(dz, dbz - prob.A @ dz, dy)


def socp_jvp_batch(
    P: np.ndarray,
    A: np.ndarray,
    dims: ConeDims,
    z: np.ndarray,
    s: np.ndarray,
    y: np.ndarray,
    dq: np.ndarray,
    dA: np.ndarray,
    db: np.ndarray,
) -> np.ndarray:
    """dz of K problems of one shape along c tangents each, in one batched solve: P (n, n)
    shared; A (K, m, n); z (K, n), s, y (K, m); dq (K, n, c), dA (K, m, n, c), db (K, m, c) →
    dz (K, n, c). The same system as :func:`socp_jvp`; a singular M is solved by least squares."""
    K, m, n = A.shape
    c = dq.shape[-1]
    M = np.zeros((K, n + m, n + m))
    rhs = np.empty((K, n + m, c))
    Ps = 0.5 * (P + P.T)
    for k in range(K):
        Ay = arrow(y[k], dims)
        M[k, :n, :n] = Ps
        M[k, :n, n:] = A[k].T
        M[k, n:, :n] = -Ay @ A[k]
        M[k, n:, n:] = arrow(s[k], dims)
        rhs[k, :n] = -(dq[k] + np.einsum("mnc,m->nc", dA[k], y[k]))
        rhs[k, n:] = -Ay @ (db[k] - np.einsum("mnc,n->mc", dA[k], z[k]))
    try:
        out = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        out = np.stack([solve_linear(M[k], rhs[k]) for k in range(K)])
    return out[:, :n]


def socp_vjp(
    prob: SOCP, sol: SOCPSolution, gz: np.ndarray, gy: np.ndarray | None = None
) -> Cotangent:
    """∂L/∂(P, q, A, b) of L = g_zᵀz + g_yᵀy (reverse mode: one solve with Mᵀ)."""
    n, m = prob.n, prob.dims.size
    g = np.concatenate([gz, np.zeros(m) if gy is None else gy])
    w = solve_linear(kkt_matrix(prob, sol.s, sol.y).T, g)
    w1 = w[:n]
    v = arrow(sol.y, prob.dims) @ w[n:]
    gP = -0.5 * (np.outer(w1, sol.z) + np.outer(sol.z, w1))
    return Cotangent(gP, -w1, np.outer(v, sol.z) - np.outer(sol.y, w1), -v)

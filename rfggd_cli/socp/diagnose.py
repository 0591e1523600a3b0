r"""Infeasibility diagnosis of an SOCP's rows (RFGGD's Case 2 beyond QPs): which rows and cones
to relax, and by how much.

For rows G z ≤ h and cones ‖F_j z + g_j‖₂ ≤ c_jᵀz + d_j, the minimum-slack program

    min_{z, s, t}  Σ_i s_i² + Σ_j t_j²   s.t.   G z ≤ h + s,   s ≥ 0,
                                                ‖F_j z + g_j‖₂ ≤ c_jᵀz + d_j + t_j,   t_j ≥ 0,

is always feasible; its slacks s*, t* are unique (the objective is strictly convex in them,
and the optimal residuals are unique), zero exactly when the rows are feasible. It is solved as
the SOCP min σ s.t. ‖(s, t)‖₂ ≤ σ and the rows above (the same minimiser): with a linear
objective an interior point method leaves σ, and so every slack of a feasible problem, within
its gap (~1e-10) of 0, where the squares would leave the slacks within its square root.
The limiting set is {i : s*_i > τ} ∪ {j : t*_j > τ}, τ = tol · max(1, the largest finite
|h_i|, |d_j|). By the envelope theorem the value
V = Σ s*² + Σ t*² moves with the data as

    ∂V/∂h_i = −2 s*_i,   ∂V/∂d_j = −2 t*_j,   ∂V/∂g_j = 2 t*_j w_j/‖w_j‖ (w_j = F_j z* + g_j),

so the slacks weight the limiting rows' gradients as they do for the QP layer
(:mod:`rfggd_cli.qp.diagnose`, the case with no cones). Rows with h_i = +∞ are no rows; a row
with h_i = −∞ needs an infinite slack (s_i = +∞, limiting) and the rest is diagnosed without it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp.problem import NormCone, socp_from_rows
from rfggd_cli.socp.solve import solve_socp


@dataclass(frozen=True)
class ConeDiagnosis:
    """s* (p,) per row, t* (N,) per cone, their limiting masks, z* (n,), the slack program's
    status (OPTIMAL unless the data are not finite) and its value V = Σ s*² + Σ t*²."""

    slacks: np.ndarray
    cone_slacks: np.ndarray
    limiting: np.ndarray
    cone_limiting: np.ndarray
    z: np.ndarray
    status: QPStatus
    value: float


def diagnose_socp(
    G: np.ndarray, h: np.ndarray, cones: Sequence[NormCone], tol: float = 1e-7
) -> ConeDiagnosis:
    """The minimum-slack program above for the rows G (p, n), h (p,) and the ``cones``."""
    G = np.asarray(G, dtype=float)
    h = np.asarray(h, dtype=float)
    p, n = G.shape
    N = len(cones)
    never = h == -np.inf
    rows = np.flatnonzero(np.isfinite(h))
    r = rows.size
    nv = n + r + N + 1  # (z, s of the finite rows, t, σ ≥ ‖(s, t)‖)
    Gs = np.zeros((2 * r + N, nv))
    Gs[:r, :n] = G[rows]
    Gs[:r, n : n + r] = -np.eye(r)
    Gs[r : 2 * r, n : n + r] = -np.eye(r)
    Gs[2 * r :, n + r : n + r + N] = -np.eye(N)
    hs = np.concatenate([h[rows], np.zeros(r + N)])
    sigma = np.zeros(nv)
    sigma[-1] = 1.0
    slack_part = np.hstack([np.zeros((r + N, n)), np.eye(r + N), np.zeros((r + N, 1))])
    lifted = [NormCone(slack_part, np.zeros(r + N), sigma, 0.0)]
    for j, cone in enumerate(cones):
        F = np.asarray(cone.F, dtype=float).reshape(-1, n)
        c = np.zeros(nv)
        c[:n] = cone.c
        c[n + r + j] = 1.0
        lifted.append(
            NormCone(np.hstack([F, np.zeros((F.shape[0], r + N + 1))]), cone.g, c, cone.d)
        )
    sol = solve_socp(socp_from_rows(np.zeros((nv, nv)), sigma, Gs, hs, lifted))
    slacks = np.zeros(p)
    slacks[never] = np.inf
    if sol.status != QPStatus.OPTIMAL:
        nan = np.full(N, np.nan)
        slacks[rows] = np.nan
        return ConeDiagnosis(slacks, nan, never, np.zeros(N, bool), sol.z[:n], sol.status, np.nan)
    slacks[rows] = np.maximum(sol.z[n : n + r], 0.0)
    cone_slacks = np.maximum(sol.z[n + r : n + r + N], 0.0)
    finite = [abs(float(c.d)) for c in cones] + list(np.abs(h[rows]))
    tau = tol * max(1.0, *finite) if finite else tol
    value = float(np.sum(slacks[rows] ** 2) + np.sum(cone_slacks**2))
    return ConeDiagnosis(
        slacks, cone_slacks, never | (slacks > tau), cone_slacks > tau, sol.z[:n], sol.status, value
    )

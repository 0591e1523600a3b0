r"""Infeasibility diagnosis (paper §V-B, Case 2): which constraints to relax, and by how much.

For an infeasible set {z : G z ≤ h} solve the minimum-slack problem

    min_{z, s}  Σ_j s_j²   s.t.   G z ≤ h + s,   s ≥ 0,

whose optimal slack vector s* is unique (the objective is strictly convex in s and the optimal
residual (Gz − h)₊ is unique). The limiting set is L = {j : s*_j > τ}, τ = 1e-9 · max(1, ‖h‖_∞).
For a feasible problem s* = 0 and L is empty. The multipliers of the slack problem are 2 s*, so
∇_θ ½Σ s*_j² = Σ_{j∈L} s*_j ∇_θ(G_j z − h_j) at fixed z (envelope theorem); RFGGD uses s* as the
weights of the limiting constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from rfggd_cli.qp.solve import solve_qp


@dataclass(frozen=True)
class InfeasibilityDiagnosis:
    """slacks: s* (B, p); limiting: bool mask of L (B, p); z: the minimiser's z (B, n)."""

    slacks: torch.Tensor
    limiting: torch.Tensor
    z: torch.Tensor


def slack_problem(G: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Standard-form data (P, q, G', h') of the minimum-slack QP over w = (z, s); G (B,p,n)."""
    B, p, n = G.shape
    dt = G.dtype
    P = torch.zeros(B, n + p, n + p, dtype=dt)
    P[:, n:, n:] = 2.0 * torch.eye(p, dtype=dt)
    q = torch.zeros(B, n + p, dtype=dt)
    eye = torch.eye(p, dtype=dt).expand(B, p, p)
    top = torch.cat([G, -eye], dim=2)
    bottom = torch.cat([torch.zeros(B, p, n, dtype=dt), -eye], dim=2)
    Gs = torch.cat([top, bottom], dim=1)
    hs = torch.cat([h, torch.zeros(B, p, dtype=dt)], dim=1)
    return P, q, Gs, hs


def diagnose_infeasibility(
    G: torch.Tensor, h: torch.Tensor, *, backend: str = "fast", tol: float = 1e-9
) -> InfeasibilityDiagnosis:
    """Minimum-slack relaxation of G z ≤ h; batched (B,p,n), (B,p) or unbatched (p,n), (p,)."""
    unbatched = G.ndim == 2
    Gb = G.detach().to(torch.float64)
    hb = h.detach().to(torch.float64)
    if unbatched:
        Gb, hb = Gb.unsqueeze(0), hb.unsqueeze(0)
    n = Gb.shape[2]
    sol = solve_qp(*slack_problem(Gb, hb), backend=backend)
    w = sol.z
    s = torch.clamp(w[:, n:], min=0.0)
    scale = torch.clamp(hb.abs().amax(dim=1, keepdim=True), min=1.0)
    limiting = s > tol * scale
    z = w[:, :n]
    if unbatched:
        return InfeasibilityDiagnosis(s[0], limiting[0], z[0])
    return InfeasibilityDiagnosis(s, limiting, z)


def limiting_constraints(G: torch.Tensor, h: torch.Tensor) -> list[np.ndarray]:
    """Indices of the limiting constraints of each problem of a batch (empty if feasible)."""
    d = diagnose_infeasibility(G if G.ndim == 3 else G.unsqueeze(0), h if h.ndim == 2 else h[None])
    return [np.flatnonzero(row) for row in d.limiting.numpy()]

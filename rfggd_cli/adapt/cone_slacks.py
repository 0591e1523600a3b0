r"""Case 2's minimum-slack problem at a conic controller's failing step: the cones relaxed too.

At a controller with norm bounds ‖u_I‖₂ ≤ c_I and robust rows ĉ_j − ĝ_j u ≥ σ̂_j ‖(1, u)‖₂
(:mod:`rfggd_cli.control.cbf_clf_qp`; rows scaled to unit norm in the inputs as in
:mod:`rfggd_cli.adapt.assess`, σ̂_j = σ_j/‖G_j,u‖), the problem is

    min Σ_j s_j² + Σ_I t_I²   s.t.  ĝ_j u ≤ ĉ_j + s_j (linear rows),
                                    ‖(σ̂_j, σ̂_j u)‖₂ ≤ ĉ_j − ĝ_j u + s_j (robust rows),
                                    ‖u_I‖₂ ≤ c_I + t_I (norm bounds),   s, t ≥ 0,

solved by :func:`rfggd_cli.socp.diagnose.diagnose_socp`: a robust row's slack relaxes its
radius as a linear row's relaxes its bound, so it is that row's s_j (its name is limiting, its
weight s_j/‖G_j,u‖); the norm bounds' t_I enter I = ½(Σ s² + Σ t²). By the envelope theorem
(the multipliers are the slacks), beside the rows' terms Σ w_j (∇θC1_j − ∇θG_j z*), the exact
direction c = −∇θI has the cones' (:func:`cone_direction`),

    − Σ_robust w_j ‖(1, u*)‖₂ ∇θ|σ_j|   +   Σ_I t_I ∇θ c_I,

both through the failing state x_T (σ and c_I depend on t and x only): ∇θ = ∂/∂x · ∂x_T/∂θ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class StepCones:
    """A conic controller's cones at one state: each norm bound's (input indices, c_I) and
    each robust row's (row of G, |σ_j|)."""

    norm_bounds: tuple[tuple[tuple[int, ...], float], ...] = ()
    robust: tuple[tuple[int, float], ...] = ()


def step_cones(controller: Any, t: float, x: np.ndarray) -> StepCones | None:
    """The cones of ``controller`` (a CBFCLFQP) at (t, x (n_x,)); None for a QP controller."""
    if not controller.conic:
        return None
    xb = np.asarray(x, dtype=float)[None]
    norms = tuple((nb.indices, float(np.real(nb.rhs(t, xb))[0])) for nb in controller.norm_bounds)
    robust = tuple((rr.row, abs(float(np.real(rr.value(t, xb))[0]))) for rr in controller.robust)
    return StepCones(norms, robust)


def cone_slacks(G: np.ndarray, C1: np.ndarray, norms: np.ndarray, rows: np.ndarray,
                n_u: int, cones: StepCones) -> tuple[Any, np.ndarray, np.ndarray]:  # fmt: skip
    """The problem above for the rows ``rows`` (indices into G (p, n_z), C1 (p,); the CLF rows
    left out) with their norms ‖G_j,u‖ ``norms`` (p,). Returns the diagnosis, the slacks of the
    rows (p,) (robust rows' from their cones) and the limiting mask of the rows (p,)."""
    from rfggd_cli.socp import NormCone
    from rfggd_cli.socp.diagnose import diagnose_socp

    robust = {j: s for j, s in cones.robust if j in set(rows.tolist())}
    lin = np.array([j for j in rows if j not in robust], dtype=int)
    eye = np.eye(n_u)
    cones_ = [NormCone(eye[list(ix)], np.zeros(len(ix)), np.zeros(n_u), c)
              for ix, c in cones.norm_bounds]  # fmt: skip
    for j, sigma in robust.items():
        s = sigma / norms[j]
        F = np.vstack([np.zeros((1, n_u)), s * eye])
        g = np.concatenate([[s], np.zeros(n_u)])
        cones_.append(NormCone(F, g, -G[j, :n_u] / norms[j], float(C1[j] / norms[j])))
    diag = diagnose_socp(G[lin, :n_u] / norms[lin, None], C1[lin] / norms[lin], cones_)
    slacks = np.zeros(C1.shape[0])
    limiting = np.zeros(C1.shape[0], dtype=bool)
    slacks[lin], limiting[lin] = diag.slacks, diag.limiting
    first = len(cones.norm_bounds)
    for k, j in enumerate(robust):
        slacks[j], limiting[j] = diag.cone_slacks[first + k], diag.cone_limiting[first + k]
    return diag, slacks, limiting


def cone_direction(
    controller: Any, t: float, x: np.ndarray, d_x: np.ndarray, z: np.ndarray,
    weights: np.ndarray, t_I: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """The cones' terms of c = −∇θI (module docstring) at the failing state x (n_x,) with
    ∂x_T/∂θ ``d_x`` (n_x, n_θ), the slack problem's z* (n_z,), the rows' weights (p,) and the
    norm bounds' slacks t_I; complex-step derivatives of σ_j and c_I in x. Returns (n_θ,)."""
    from rfggd_cli.complex_step import jacobians

    c = np.zeros(d_x.shape[1])
    u = z[: controller.n_u]
    xb, tb = np.asarray(x, dtype=float)[None], np.array([t])
    for rr in controller.robust:
        if weights[rr.row] > 0 and callable(rr.sigma):
            (ds,) = jacobians(lambda t_, x_, rr=rr: rr.value(t_, x_), (tb, xb), (1,))
            sign = np.sign(float(np.real(rr.value(t, xb))[0]))
            c -= weights[rr.row] * math.hypot(1.0, *u) * sign * (ds[0] @ d_x)
    for k, nb in enumerate(controller.norm_bounds):
        if t_I[k] > 0 and callable(nb.value):
            (dc,) = jacobians(lambda t_, x_, nb=nb: nb.rhs(t_, x_), (tb, xb), (1,))
            c += t_I[k] * (dc[0] @ d_x)
    return c


__all__ = ["StepCones", "cone_direction", "cone_slacks", "step_cones"]

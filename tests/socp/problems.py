"""Random SOCPs in rows, and an independent reference solution for them.

The reference is cvxpy + Clarabel (its own canonicalisation, tight tolerances), refined where
needed: an interior point method leaves a cone whose slack and dual both lie on the boundary
about √gap ≈ 1e-6 off in angle, and z as far off, which is above the 1e-7 the solutions are
compared to. The refinement is scipy's root finder on the Lagrangian of the constraints active
at cvxpy's answer, written with the gradient of ‖F z + g‖ (no cones, no Jordan products):

    P z + q + G_Aᵀ μ + Σ_j λ_j (F_jᵀ(F_j z + g_j)/‖F_j z + g_j‖ − c_j) = 0,
    G_A z = h_A,    ‖F_j z + g_j‖ = c_jᵀz + d_j,

accepted only when it converges with μ, λ ≥ 0 and every other constraint still holding.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.optimize import root

from rfggd_cli.socp import NormCone


@dataclass(frozen=True)
class RowProblem:
    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    cones: list[NormCone]


def random_problem(rng: np.random.Generator, infeasible: bool = False) -> RowProblem:
    """n ∈ {2, 3, 4}, 0-3 linear rows and 1-2 cones of size 2-4, strictly feasible at a random
    z₀ (the cones' d set so); ``infeasible``: two disjoint balls added, ‖z − a‖ ≤ r, ‖z − b‖ ≤ r."""
    n = int(rng.integers(2, 5))
    L = rng.normal(size=(n, n))
    P = L @ L.T + 0.1 * np.eye(n)
    q = rng.normal(size=n) * rng.uniform(0.5, 3.0)
    z0 = rng.normal(size=n) * 0.3
    p = int(rng.integers(0, 4))
    G = rng.normal(size=(p, n))
    h = G @ z0 + rng.uniform(0.05, 1.0, size=p)
    cones = []
    for _ in range(int(rng.integers(1, 3))):
        k = int(rng.integers(2, 5))
        F, g, c = (
            rng.normal(size=(k - 1, n)),
            rng.normal(size=k - 1) * 0.3,
            rng.normal(size=n) * 0.3,
        )
        d = np.linalg.norm(F @ z0 + g) - c @ z0 + rng.uniform(0.05, 1.0)
        cones.append(NormCone(F, g, c, float(d)))
    if infeasible:
        a = rng.normal(size=n)
        u = rng.normal(size=n)
        r = rng.uniform(0.1, 1.0)
        b = a + u / np.linalg.norm(u) * 2.0 * r * rng.uniform(1.05, 2.0)
        for centre in (a, b):
            cones.append(NormCone(np.eye(n), -centre, np.zeros(n), float(r)))
    return RowProblem(P, q, G, h, cones)


@dataclass(frozen=True)
class Reference:
    status: str  # cvxpy's
    z: np.ndarray | None
    objective: float
    refined: bool


def reference_solution(prob: RowProblem) -> Reference:
    """cvxpy + Clarabel, refined on the active constraints' Lagrangian when that is possible."""
    n = prob.q.shape[0]
    z = cp.Variable(n)
    cons = [prob.G @ z <= prob.h] if prob.h.size else []
    cons += [cp.norm(c.F @ z + c.g) <= c.c @ z + c.d for c in prob.cones]
    objective = cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(prob.P)) + prob.q @ z)
    problem = cp.Problem(objective, cons)
    tol = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "max_iter": 400}
    with warnings.catch_warnings():  # "solution may be inaccurate": what the refinement is for
        warnings.simplefilter("ignore", UserWarning)
        attempts = (("CLARABEL", tol), ("CLARABEL", {}), ("SCS", {"eps": 1e-10}))
        for solver, options in attempts:  # tight first; Clarabel's defaults; then SCS
            try:
                problem.solve(solver=solver, **options)
                break
            except cp.error.SolverError:
                continue
        else:
            return Reference("solver_error", None, float("nan"), False)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        return Reference(problem.status, None, float("nan"), False)
    zc = np.asarray(z.value, dtype=float)
    refined = _refine(prob, zc)
    zr = zc if refined is None else refined
    obj = float(0.5 * zr @ prob.P @ zr + prob.q @ zr)
    return Reference(problem.status, zr, obj, refined is not None)


def _refine(prob: RowProblem, z0: np.ndarray) -> np.ndarray | None:
    n = z0.shape[0]
    act = np.flatnonzero(np.abs(prob.G @ z0 - prob.h) < 1e-5) if prob.h.size else np.zeros(0, int)
    cones = []
    for c in prob.cones:
        w = c.F @ z0 + c.g
        if abs(np.linalg.norm(w) - (c.c @ z0 + c.d)) < 1e-5:
            if np.linalg.norm(w) < 1e-6:
                return None  # at the apex: not smooth, no refinement
            cones.append(c)
    Ga, ha = prob.G[act], prob.h[act]

    def equations(v: np.ndarray) -> np.ndarray:
        zz, mu, lam = v[:n], v[n : n + act.size], v[n + act.size :]
        grad = prob.P @ zz + prob.q + Ga.T @ mu
        cone_rows = []
        for lj, c in zip(lam, cones, strict=True):
            w = c.F @ zz + c.g
            grad = grad + lj * (c.F.T @ w / np.linalg.norm(w) - c.c)
            cone_rows.append(np.linalg.norm(w) - c.c @ zz - c.d)
        return np.concatenate([grad, Ga @ zz - ha, np.array(cone_rows)])

    start = np.concatenate([z0, np.zeros(act.size), np.zeros(len(cones))])
    # multipliers from least squares at z0, then Newton-type root finding on all unknowns
    J = (
        np.column_stack(
            [Ga.T]
            + [
                (c.F.T @ (c.F @ z0 + c.g) / np.linalg.norm(c.F @ z0 + c.g) - c.c)[:, None]
                for c in cones
            ]
        )
        if act.size + len(cones)
        else np.zeros((n, 0))
    )
    if J.shape[1]:
        start[n:] = np.linalg.lstsq(J, -(prob.P @ z0 + prob.q), rcond=None)[0]
    sol = root(equations, start, method="hybr", options={"xtol": 1e-15})
    v = sol.x
    zz = v[:n]
    ok = (
        np.abs(equations(v)).max() < 1e-11
        and (v[n:] >= -1e-12).all()
        and np.abs(zz - z0).max() < 1e-4
        and (prob.G @ zz <= prob.h + 1e-11).all()
        and all(np.linalg.norm(c.F @ zz + c.g) <= c.c @ zz + c.d + 1e-11 for c in prob.cones)
    )
    return zz if ok else None


def check_against_cvxpylayers(prob: RowProblem, w: np.ndarray) -> float:
    """∂(wᵀz)/∂(q, G, h, the one cone's F, g, c, d) of ``prob`` by rfggd (solve_socp, socp_vjp)
    and by cvxpylayers (diffcp with Clarabel inside), asserted equal to 1e-4 of each gradient's
    size (cvxpylayers' unpolished answer, tests/socp/test_derivative.py); returns the largest
    difference."""
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.socp import socp_from_rows, socp_vjp, solve_socp
    from rfggd_cli.socp.problem import row_gradients

    (cone,) = prob.cones
    socp = socp_from_rows(prob.P, prob.q, prob.G, prob.h, [cone])
    sol = solve_socp(socp)
    ours = socp_vjp(socp, sol, w)
    rows = row_gradients(socp, ours.A, ours.b)
    (n,), (p, _), k = prob.q.shape, prob.G.shape, cone.F.shape[0]
    z = cp.Variable(n)
    qp, Gp, hp = cp.Parameter(n), cp.Parameter((p, n)), cp.Parameter(p)
    Fp, gp, cp_, dp = cp.Parameter((k, n)), cp.Parameter(k), cp.Parameter(n), cp.Parameter()
    objective = cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(prob.P)) + qp @ z)
    problem = cp.Problem(objective, [Gp @ z <= hp, cp.norm(Fp @ z + gp) <= cp_ @ z + dp])
    layer = CvxpyLayer(problem, parameters=[qp, Gp, hp, Fp, gp, cp_, dp], variables=[z])
    values = (prob.q, prob.G, prob.h, cone.F, cone.g, cone.c, cone.d)
    params = [torch.tensor(np.asarray(v, dtype=float), requires_grad=True) for v in values]
    (zr,) = layer(*params, solver_args={"solve_method": "Clarabel"})
    np.testing.assert_allclose(sol.z, zr.detach().numpy(), atol=1e-5)
    grads = torch.autograd.grad((torch.tensor(w) * zr).sum(), params)
    mine = [ours.q, rows.G, rows.h, *(getattr(rows.cones[0], f) for f in "Fgcd")]
    worst = 0.0
    for name, a, b in zip(["q", "G", "h", "F", "g", "c", "d"], mine, grads, strict=True):
        a, b = np.asarray(a, dtype=float), b.numpy()
        np.testing.assert_allclose(a, b, atol=1e-4 * (1 + np.abs(b).max()), err_msg=name)
        worst = max(worst, float(np.abs(a - b).max()))
    return worst

"""Random problem generators shared by the QP tests."""

from __future__ import annotations

import cvxpy as cp
import numpy as np


def random_problem(rng: np.random.Generator, n: int, p: int, kind: str):
    """A feasible problem with a unique solution: kind 'qp' (P ≻ 0), 'lp' (P = 0, boxed), 'psd'.

    The feasible set contains a ball around a random point (strictly feasible, Slater holds);
    LPs and rank-deficient QPs get a box so they are bounded.
    """
    G = rng.normal(size=(p, n))
    x0 = rng.normal(size=n)
    h = G @ x0 + rng.uniform(0.05, 1.0, size=p)
    if kind == "qp":
        A = rng.normal(size=(n, n))
        P = A @ A.T + 0.1 * np.eye(n)
    else:
        P = np.zeros((n, n))
        if kind == "psd":
            a = rng.normal(size=(n, 1))
            P = a @ a.T
        box = 2.0 + np.abs(x0)
        G = np.vstack([G, np.eye(n), -np.eye(n)])
        h = np.concatenate([h, box, box])
    q = rng.normal(size=n)
    return P, q, G, h


def cvxpy_clarabel(P, q, G, h):
    """Independent reference: cvxpy + Clarabel at tight tolerances; returns (z, λ, status)."""
    z = cp.Variable(q.shape[0])
    cons = [G @ z <= h]
    obj = 0.5 * cp.quad_form(z, cp.psd_wrap(0.5 * (P + P.T))) + q @ z
    prob = cp.Problem(cp.Minimize(obj), cons)
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    return z.value, cons[0].dual_value, prob.status

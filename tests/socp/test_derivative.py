"""SOCP derivatives: a hand-derived Jacobian, central differences, the adjoint identity between
forward and reverse mode, the row map, and cvxpylayers (diffcp) on a batch of problems."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from rfggd_cli.socp import NormCone, row_gradients, socp_from_rows, socp_jvp, socp_vjp, solve_socp
from tests.socp.problems import random_problem

EPS = 1e-6
CLARABEL = {
    "solve_method": "Clarabel",
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
}


def _feasible(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        rp = random_problem(rng)
        prob = socp_from_rows(rp.P, rp.q, rp.G, rp.h, rp.cones)
        yield rng, rp, prob, solve_socp(prob)


def test_the_jacobian_of_the_projection_onto_a_ball_by_hand():
    """z(p) = r p/‖p‖ (‖p‖ > r): ∂z/∂p = (r/‖p‖)(I − p̂p̂ᵀ); q = −p, so ∂z/∂q = −∂z/∂p."""
    p, r = np.array([1.0, 2.0, -0.5]), 0.7
    cone = NormCone(np.eye(3), np.zeros(3), np.zeros(3), r)
    prob = socp_from_rows(np.eye(3), -p, np.zeros((0, 3)), np.zeros(0), [cone])
    sol = solve_socp(prob)
    pn = np.linalg.norm(p)
    J = (r / pn) * (np.eye(3) - np.outer(p, p) / pn**2)
    forward = np.column_stack([socp_jvp(prob, sol, dq=-e).z for e in np.eye(3)])
    reverse = np.vstack([-socp_vjp(prob, sol, e).q for e in np.eye(3)])
    np.testing.assert_allclose(forward, J, atol=1e-12)
    np.testing.assert_allclose(reverse, J, atol=1e-12)


def test_forward_mode_against_central_differences():
    worst = 0.0
    for rng, _, prob, sol in _feasible(3, 40):
        for name in ("P", "q", "A", "b"):
            base = getattr(prob, name)
            d = rng.normal(size=base.shape)
            if name == "P":
                d = d + d.T
            plus = solve_socp(dataclasses.replace(prob, **{name: base + EPS * d}))
            minus = solve_socp(dataclasses.replace(prob, **{name: base - EPS * d}))
            t = socp_jvp(prob, sol, **{"d" + name: d})
            for part in ("z", "s", "y"):
                fd = (getattr(plus, part) - getattr(minus, part)) / (2 * EPS)
                err = np.abs(getattr(t, part) - fd).max() / (1 + np.abs(fd).max())
                worst = max(worst, err)
    print(f"central differences: {worst:.1e}")
    assert worst <= 1e-6, worst


def test_reverse_mode_is_the_adjoint_of_forward_mode():
    """⟨g_z, dz⟩ + ⟨g_y, dy⟩ = ⟨∂L/∂P, dP⟩ + ⟨∂L/∂q, dq⟩ + ⟨∂L/∂A, dA⟩ + ⟨∂L/∂b, db⟩."""
    for rng, _, prob, sol in _feasible(4, 40):
        n, m = prob.n, prob.dims.size
        dP = rng.normal(size=(n, n))
        dP = dP + dP.T
        dq, dA, db = rng.normal(size=n), rng.normal(size=(m, n)), rng.normal(size=m)
        gz, gy = rng.normal(size=n), rng.normal(size=m)
        t = socp_jvp(prob, sol, dP, dq, dA, db)
        c = socp_vjp(prob, sol, gz, gy)
        lhs = gz @ t.z + gy @ t.y
        rhs = np.sum(c.P * dP) + c.q @ dq + np.sum(c.A * dA) + c.b @ db
        assert abs(lhs - rhs) <= 1e-10 * (1 + abs(lhs)), (lhs, rhs)


def _with_cone_field(rp, j: int, field: str, value) -> np.ndarray:
    """z of ``rp`` with field ``field`` of its cone j replaced by ``value``."""
    cones = list(rp.cones)
    cones[j] = dataclasses.replace(cones[j], **{field: float(value) if field == "d" else value})
    return solve_socp(socp_from_rows(rp.P, rp.q, rp.G, rp.h, cones)).z


def test_row_gradients_against_central_differences_of_the_rows():
    """∂(g_zᵀz)/∂(G, h, F, g, c, d) through :func:`row_gradients`, against differences of
    the rows."""
    for rng, rp, prob, sol in _feasible(5, 20):
        gz = rng.normal(size=prob.n)
        back = socp_vjp(prob, sol, gz)
        grads = row_gradients(prob, back.A, back.b)
        j = int(rng.integers(len(rp.cones)))
        for field in ("F", "g", "c", "d"):
            value = np.asarray(getattr(rp.cones[j], field), dtype=float)
            d = rng.normal(size=value.shape)
            plus = _with_cone_field(rp, j, field, value + EPS * d)
            minus = _with_cone_field(rp, j, field, value - EPS * d)
            fd = gz @ (plus - minus) / (2 * EPS)
            an = float(np.sum(np.asarray(getattr(grads.cones[j], field)) * d))
            assert abs(fd - an) <= 1e-6 * (1 + abs(fd)), (field, fd, an)
        if rp.h.size:
            dh = rng.normal(size=rp.h.size)
            plus = solve_socp(socp_from_rows(rp.P, rp.q, rp.G, rp.h + EPS * dh, rp.cones)).z
            minus = solve_socp(socp_from_rows(rp.P, rp.q, rp.G, rp.h - EPS * dh, rp.cones)).z
            fd = gz @ (plus - minus) / (2 * EPS)
            assert abs(fd - grads.h @ dh) <= 1e-6 * (1 + abs(fd))


def test_against_cvxpylayers():
    """Gradients of Σ w·z w.r.t. q, h, F, g, c, d on eight problems of one shape (one linear row,
    one cone of size 3), against cvxpylayers with Clarabel inside diffcp."""
    import cvxpy as cp
    from cvxpylayers.torch import CvxpyLayer

    rng = np.random.default_rng(6)
    n = 3
    L = rng.normal(size=(n, n)) + 2 * np.eye(n)
    P = L @ L.T
    z = cp.Variable(n)
    qp, Gp, hp = cp.Parameter(n), cp.Parameter((1, n)), cp.Parameter(1)
    Fp, gp, cp_, dp = cp.Parameter((2, n)), cp.Parameter(2), cp.Parameter(n), cp.Parameter()
    objective = cp.Minimize(0.5 * cp.sum_squares(L.T @ z) + qp @ z)
    cons = [Gp @ z <= hp, cp.norm(Fp @ z + gp) <= cp_ @ z + dp]
    layer = CvxpyLayer(
        cp.Problem(objective, cons), parameters=[qp, Gp, hp, Fp, gp, cp_, dp], variables=[z]
    )
    worst, worst_grad = 0.0, 0.0
    for k in range(8):
        q = rng.normal(size=n) * 2
        G, F, g, c = (
            rng.normal(size=(1, n)),
            rng.normal(size=(2, n)),
            rng.normal(size=2) * 0.3,
            rng.normal(size=n) * 0.3,
        )
        h = np.array([0.3])
        d = float(np.linalg.norm(g) + 0.4)
        w = rng.normal(size=n)
        prob = socp_from_rows(P, q, G, h, [NormCone(F, g, c, d)])
        sol = solve_socp(prob)
        ours = socp_vjp(prob, sol, w)
        rows = row_gradients(prob, ours.A, ours.b)
        params = [
            torch.tensor(v, dtype=torch.float64, requires_grad=True) for v in (q, G, h, F, g, c, d)
        ]
        (zr,) = layer(*params, solver_args=CLARABEL)
        # diffcp's Clarabel answer carries the interior point's angle error on a cone with slack
        # and dual on the boundary (~√gap; ours is polished, tests/socp/test_solve.py): z and
        # the gradients agree to what that error leaves
        np.testing.assert_allclose(sol.z, zr.detach().numpy(), atol=1e-5)
        worst = max(worst, np.abs(sol.z - zr.detach().numpy()).max())
        grads = torch.autograd.grad((torch.tensor(w) * zr).sum(), params)
        ref = [g_.numpy() for g_ in grads]
        mine = [
            ours.q,
            rows.G,
            rows.h,
            rows.cones[0].F,
            rows.cones[0].g,
            rows.cones[0].c,
            rows.cones[0].d,
        ]
        for name, a, b in zip(["q", "G", "h", "F", "g", "c", "d"], mine, ref, strict=True):
            np.testing.assert_allclose(
                np.asarray(a, dtype=float), b, atol=2e-5, err_msg=f"{name}, problem {k}"
            )
            worst_grad = max(worst_grad, float(np.abs(np.asarray(a, dtype=float) - b).max()))
    print(f"cvxpylayers: z {worst:.1e}, gradients {worst_grad:.1e}")
    assert worst_grad > 0.0 and worst < 1e-5  # the comparison ran on all eight

"""QP layer gradients: gradcheck, differences of Clarabel, closed forms, cvxpylayers."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
import torch

from rfggd_cli.qp import kkt, solve_qp
from tests import reference

T = torch.float64


def t(a, grad=False):
    return torch.tensor(np.asarray(a, dtype=float), dtype=T, requires_grad=grad)


def planted_problem(rng, n, p, n_active, lp=False):
    """A QP (or LP if lp and n_active == n) with a planted solution z*, active set and λ* ≥ 0.5.

    Active constraints have g_iᵀz* = h_i and λ_i ∈ [0.5, 1.5]; inactive ones have slack ≥ 0.5,
    so the active set is stable under small perturbations and strict complementarity holds.
    """
    G = rng.normal(size=(p, n))
    z = rng.normal(size=n)
    lam = np.zeros(p)
    lam[:n_active] = rng.uniform(0.5, 1.5, n_active)
    h = G @ z + np.where(np.arange(p) < n_active, 0.0, rng.uniform(0.5, 1.5, p))
    if lp:
        P = np.zeros((n, n))
    else:
        A = rng.normal(size=(n, n))
        P = A @ A.T + 0.5 * np.eye(n)
    q = -P @ z - G.T @ lam
    return P, q, G, h, z


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n_active", [0, 1, 2, 3])
def test_gradcheck_qp(seed, n_active):
    P, q, G, h, _ = planted_problem(np.random.default_rng(seed), 3, 5, n_active)
    args = (t(P, True), t(q, True), t(G, True), t(h, True))
    assert torch.autograd.gradcheck(lambda *a: solve_qp(*a).z, args, eps=1e-6, atol=1e-7)


def test_gradcheck_lp_vertex_and_batch():
    rng = np.random.default_rng(7)
    probs = [planted_problem(rng, 3, 6, 3, lp=True) for _ in range(4)]
    P, q, G, h = (t(np.stack([pr[i] for pr in probs]), True) for i in range(4))
    sol = solve_qp(P, q, G, h)
    np.testing.assert_allclose(
        sol.z.detach().numpy(), np.stack([pr[4] for pr in probs]), atol=1e-10
    )
    f = lambda q, G, h: solve_qp(P.detach(), q, G, h).z  # noqa: E731
    assert torch.autograd.gradcheck(f, (q, G, h), eps=1e-6, atol=1e-7)


def _clarabel_z(P, q, G, h):
    sol = solve_qp(t(P), t(q), t(G), t(h), backend="clarabel")
    return sol.z.numpy()


def test_gradients_match_central_differences_of_reference_solver():
    P, q, G, h, _ = planted_problem(np.random.default_rng(11), 4, 7, 2)
    w = np.random.default_rng(3).normal(size=4)  # loss L = wᵀz
    args = [t(P, True), t(q, True), t(G, True), t(h, True)]
    loss = (t(w) * solve_qp(*args).z).sum()
    grads = torch.autograd.grad(loss, args)
    eps = 1e-5
    base = [P, q, G, h]
    for k in (1, 2, 3):  # q, G, h (P is covered by gradcheck above)
        fd = np.zeros_like(base[k])
        for idx in np.ndindex(base[k].shape):
            plus = [b.copy() for b in base]
            minus = [b.copy() for b in base]
            plus[k][idx] += eps
            minus[k][idx] -= eps
            fd[idx] = (w @ _clarabel_z(*plus) - w @ _clarabel_z(*minus)) / (2 * eps)
        np.testing.assert_allclose(grads[k].numpy(), fd, atol=2e-5)


@pytest.mark.parametrize("make", reference.FEASIBLE, ids=lambda f: f.__name__)
def test_closed_form_jacobians(make):
    r = make()
    q, h = t(r.q, True), t(r.h, True)
    Jq, Jh = torch.autograd.functional.jacobian(
        lambda q, h: solve_qp(t(r.P), q, t(r.G), h).z, (q, h)
    )
    np.testing.assert_allclose(Jq.numpy(), r.dz_dq, atol=1e-12)
    np.testing.assert_allclose(Jh.numpy(), r.dz_dh, atol=1e-12)


def test_weakly_active_gradient_is_the_relaxing_side():
    """z₀(h) = min(h, 1) at h = 1: we return the right derivative (0), not the left (1)."""
    r = reference.weakly_active()
    h = t(r.h, True)
    z0 = solve_qp(t(r.P), t(r.q), t(r.G), h).z[0]
    (g,) = torch.autograd.grad(z0, h)
    eps = 1e-6
    zr = solve_qp(t(r.P), t(r.q), t(r.G), t(r.h + eps)).z[0].item()
    zl = solve_qp(t(r.P), t(r.q), t(r.G), t(r.h - eps)).z[0].item()
    right, left = (zr - z0.item()) / eps, (z0.item() - zl) / eps
    assert g.item() == pytest.approx(right, abs=1e-9)
    assert left == pytest.approx(1.0, abs=1e-6)  # the other side really is different


def test_degenerate_vertex_gradient_is_one_sided_along_basis():
    """LP min −z₀ − 2z₁ with z₀ ≤ 1, z₁ ≤ 1, z₀ + z₁ ≤ 2, z ≥ 0: three constraints meet at (1, 1).

    The derivative is that of the vertex of the multiplier-carrying basis; it must match a one-sided
    difference in any direction that keeps the non-basic zero-margin constraints slack.
    """
    G = np.array([[1.0, 0], [0, 1.0], [1.0, 1.0], [-1.0, 0], [0, -1.0]])
    h = np.array([1.0, 1.0, 2.0, 0.0, 0.0])
    q = np.array([-1.0, -2.0])  # −q = (1, 2): the multipliers of the three are not unique
    ht = t(h, True)
    sol = solve_qp(t(np.zeros((2, 2))), t(q), t(G), ht)
    np.testing.assert_allclose(sol.z.detach().numpy(), [1.0, 1.0], atol=1e-12)
    basis = sol.active.numpy()
    assert basis[:3].sum() == 2  # two of the three zero-margin constraints carry λ
    J = torch.autograd.functional.jacobian(
        lambda h: solve_qp(t(np.zeros((2, 2))), t(q), t(G), h).z, ht
    ).numpy()
    rng = np.random.default_rng(0)
    for _ in range(5):
        d = np.zeros(5)
        d[:3] = np.where(basis[:3], rng.uniform(-1, 1, 3), 3.0)  # relax the non-basic one
        eps = 1e-4
        z1 = solve_qp(t(np.zeros((2, 2))), t(q), t(G), t(h + eps * d)).z.numpy()
        np.testing.assert_allclose((z1 - [1.0, 1.0]) / eps, J @ d, atol=1e-8)


def test_jvp_agrees_with_vjp():
    rng = np.random.default_rng(5)
    P, q, G, h, z = planted_problem(rng, 3, 5, 2)
    sol = solve_qp(t(P), t(q), t(G), t(h))
    lam = sol.lam.numpy()[None]
    act = sol.active.numpy()[None]
    dq, dG, dh = (
        rng.normal(size=(1, 3, 1)),
        rng.normal(size=(1, 5, 3, 1)),
        rng.normal(size=(1, 5, 1)),
    )
    dP = rng.normal(size=(1, 3, 3, 1))
    dz = kkt.jvp(P[None], G[None], z[None], lam, act, dP, dq, dG, dh)[0, :, 0]
    v = rng.normal(size=3)
    gP, gq, gG, gh = kkt.vjp(P[None], G[None], z[None], lam, act, v[None])
    dot = (gP[0] * dP[0, ..., 0]).sum() + gq[0] @ dq[0, :, 0]
    dot += (gG[0] * dG[0, ..., 0]).sum() + gh[0] @ dh[0, :, 0]
    assert v @ dz == pytest.approx(dot, rel=1e-10, abs=1e-12)


def cbf_clf_qp_data(rng, B):
    """CBF-CLF-QP of the leader-follower shape: z = (v, ω, δ); 3 CBF rows + 1 CLF row with slack."""
    P = np.diag([2.0, 2.0, 200.0])
    G = rng.normal(size=(B, 4, 3))
    G[:, :3, 2] = 0.0
    G[:, 3, 2] = -1.0
    h = rng.uniform(-0.5, 1.0, size=(B, 4))
    h[:, :3] = np.abs(h[:, :3]) + 0.2
    q = rng.normal(size=(B, 3)) * 0.5
    q[:, 2] = 0.0
    return P, q, G, h


def test_against_cvxpylayers_on_cbf_clf_qp():
    from cvxpylayers.torch import CvxpyLayer

    rng = np.random.default_rng(2)
    P, q, G, h = cbf_clf_qp_data(rng, 8)
    z = cp.Variable(3)
    qp, Gp, hp = cp.Parameter(3), cp.Parameter((4, 3)), cp.Parameter(4)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P) + qp @ z), [Gp @ z <= hp])
    layer = CvxpyLayer(prob, parameters=[qp, Gp, hp], variables=[z])
    args_ours = [t(q, True), t(G, True), t(h, True)]
    args_ref = [t(q, True), t(G, True), t(h, True)]
    w = t(rng.normal(size=(8, 3)))
    zo = solve_qp(t(P), *args_ours).z
    (zr,) = layer(*args_ref, solver_args={"eps": 1e-12})  # SCS to 1e-12, else it is ~1e-5 off
    np.testing.assert_allclose(zo.detach().numpy(), zr.detach().numpy(), atol=1e-9)
    go = torch.autograd.grad((w * zo).sum(), args_ours)
    gr = torch.autograd.grad((w * zr).sum(), args_ref)
    for a, b in zip(go, gr, strict=True):
        # diffcp differentiates a regularised homogeneous embedding: its gradients are a few 1e-6
        # off (nonzero ∂/∂h for slack constraints, ~4e-7 on an unconstrained problem where ours is
        # −P⁻¹w exactly; ours are checked to 2e-5 against central differences elsewhere, and the
        # inactive rows are exactly zero here).
        np.testing.assert_allclose(a.numpy(), b.numpy(), atol=5e-6)

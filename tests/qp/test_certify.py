"""Verification before reporting: KKT residuals, Farkas certificates, unboundedness, the
Clarabel fallback and the size dispatch, each visible in ``sol.detail`` / ``sol.backend``."""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from rfggd_cli.qp import _certify, batch, diagnose_arrays, solve_qp
from rfggd_cli.qp.batch import solve_arrays
from rfggd_cli.qp.reference import solve_one_clarabel
from rfggd_cli.qp.status import QPDetail, QPStatus
from tests.qp.conftest import (
    KKT_TOL,
    assert_matches_reference,
    cvxpy_clarabel,
    documented_kkt_residual,
    random_problem,
)

T = torch.float64


def t(a):
    return torch.tensor(np.asarray(a, dtype=float), dtype=T)


def test_farkas_radius_accepts_proofs_and_rejects_non_proofs():
    # z ≤ 0 and −z ≤ −1: y = (1, 1) proves it (Gᵀy = 0, hᵀy = −1 < 0)
    G, h = np.array([[1.0], [-1.0]]), np.array([0.0, -1.0])
    A, b = np.zeros((0, 1)), np.zeros(0)
    assert _certify.farkas_radius(G, h, A, b, np.array([1.0, 1.0]), np.zeros(0)) > 1e12
    # the same multipliers on a feasible set (z ≤ 1, z ≥ 0) prove nothing
    assert _certify.farkas_radius(G, np.array([1.0, 0.0]), A, b, np.ones(2), np.zeros(0)) == 0
    # the opposite halves of an equality (gap 0): the rounding-only "certificate" is rejected
    assert _certify.farkas_radius(G, np.array([0.5, -0.5]), A, b, np.ones(2), np.zeros(0)) == 0
    # a negative inequality multiplier is not a certificate
    assert _certify.farkas_radius(G, h, A, b, np.array([1.0, -1.0]), np.zeros(0)) == 0
    # an approximate certificate proves infeasibility only within a ball: radius gap/‖Gᵀy‖₁
    r = _certify.farkas_radius(G, h, A, b, np.array([1.0, 1.0 - 1e-6]), np.zeros(0))
    assert r == pytest.approx(1e6, rel=1e-3)
    # with equalities: x₁ + x₂ ≤ 3 and x₁ + x₂ = 42 (y = 1, ν = −1)
    G2, h2 = np.ones((1, 2)), np.array([3.0])
    A2, b2 = np.ones((1, 2)), np.array([42.0])
    assert _certify.farkas_radius(G2, h2, A2, b2, np.ones(1), -np.ones(1)) > 1e12


def _random_infeasible(rng, n, p):
    """Two opposite half-spaces a z ≤ β₁, −a z ≤ −β₂ with β₂ > β₁ (plus random rows)."""
    G = rng.normal(size=(p, n))
    x0 = rng.normal(size=n)
    h = G @ x0 + rng.uniform(0.1, 1.0, p)
    a = rng.normal(size=n)
    gap = rng.uniform(1e-3, 1.0)
    G = np.vstack([G, a, -a])
    h = np.concatenate([h, [a @ x0 - gap, -(a @ x0)]])
    M = rng.normal(size=(n, n))
    return M @ M.T + 0.1 * np.eye(n), rng.normal(size=n), G, h


def test_every_fast_infeasible_verdict_is_confirmed():
    """Infeasible verdicts of the fast path are confirmed by Clarabel and by the minimum-slack
    diagnosis (positive slack), and their detail names the verified certificate."""
    rng = np.random.default_rng(4)
    probs = [_random_infeasible(rng, 4, 6) for _ in range(200)]
    P, q, G, h = (np.stack([pr[k] for pr in probs]) for k in range(4))
    sol = solve_arrays(P, q, G, h)
    assert (sol.status == "infeasible").all()
    assert all("certificate verified" in d for d in sol.detail[sol.backend == "fast"])
    slack = diagnose_arrays(G, h).slacks
    assert (np.square(slack).sum(axis=1) > 0).all()
    for k in range(0, 200, 20):
        assert cvxpy_clarabel(*probs[k])[2] == "infeasible"


def test_cvxpylayers_infeasible_and_unbounded_cases_are_reported():
    """cvxpylayers tests/test_torch.py::test_infeasible (x ≥ 1, x ≤ −1) and ::test_unbounded
    (min x s.t. x ≤ 1) raise there; here they are statuses, with certificates."""
    inf = solve_qp(t([[0.0]]), t([1.0]), t([[-1.0], [1.0]]), t([-1.0, -1.0]))
    assert inf.status == "infeasible" and "certificate verified" in inf.detail
    unb = solve_qp(t([[0.0]]), t([1.0]), t([[1.0]]), t([1.0]))
    assert unb.status == "unbounded" and "certificate verified" in unb.detail
    # an unbounded LP with an equality: min z₀ s.t. z₀ − z₁ = 0, z₁ ≤ 5 (ray −(1, 1))
    unb2 = solve_qp(
        t(np.zeros((2, 2))), t([1.0, 0.0]), t([[0.0, 1.0]]), t([5.0]), t([[1.0, -1.0]]), t([0.0])
    )
    assert unb2.status == "unbounded" and unb2.backend == "fast"
    assert _certify.is_recession_descent(
        np.zeros((2, 2)),
        np.array([1.0, 0.0]),
        np.array([[0.0, 1.0]]),
        np.array([5.0]),
        np.array([[1.0, -1.0]]),
        np.array([-1.0, -1.0]),
    )


def test_fallback_to_clarabel_is_reported_in_the_detail(monkeypatch):
    """A problem the kernel cannot settle is re-solved by Clarabel (polished, verified), and
    ``detail`` says why; its neighbours keep the fast answer."""
    rng = np.random.default_rng(0)
    probs = [random_problem(rng, 3, 5, "qp") for _ in range(3)]
    P, q, G, h = (np.stack([pr[k] for pr in probs]) for k in range(4))
    A, b = np.zeros((3, 0, 3)), np.zeros((3, 0))
    from rfggd_cli.qp import _kernels  # batch imports it where a batch needs it

    real = _kernels.solve_batch

    def flaky(*args, **kw):
        z, lam, nu, act, status, detail, bad = real(*args, **kw)
        status[1], detail[1] = QPStatus.FAILED, QPDetail.UNCERTIFIED
        return z, lam, nu, act, status, detail, bad + 1

    monkeypatch.setattr(_kernels, "solve_batch", flaky)
    sol = batch.solve_batch(P, q, G, h, A, b)
    assert sol.status.tolist() == ["optimal"] * 3
    assert sol.backend.tolist() == ["fast", "clarabel", "fast"]
    assert sol.detail[1].startswith("fallback to clarabel: infeasibility not certified")
    assert "clarabel: optimal (polished" in sol.detail[1]
    for k in range(3):
        assert documented_kkt_residual(*probs[k], sol.z[k], sol.lam[k]) <= KKT_TOL


def test_size_dispatch_sends_large_sparse_problems_to_clarabel(monkeypatch):
    """Large and sparse: Clarabel (detail SIZE, polished to the same answer); large and dense:
    the kernel stays (it is the faster method on dense data)."""
    rng = np.random.default_rng(1)
    n = 12
    P = np.diag(rng.uniform(0.5, 2.0, n))
    G = np.vstack([np.eye(n), -np.eye(n)])  # box rows: 1/n of the entries are nonzero
    h = np.ones(2 * n)
    q = rng.normal(size=n) * 3
    fast = solve_qp(t(P), t(q), t(G), t(h))
    assert fast.backend == "fast"
    monkeypatch.setattr(batch, "DENSE_MAX_WORK", n * 2 * n - 1)
    big = solve_qp(t(P), t(q), t(G), t(h))
    assert big.backend == "clarabel" and big.status == "optimal"
    assert big.detail.startswith("clarabel: problem size above")
    np.testing.assert_allclose(big.z.numpy(), fast.z.numpy(), atol=1e-9)
    assert big.active.tolist() == fast.active.tolist()  # polished: the exact active set
    Pd, qd, Gd, hd = random_problem(rng, n, 2 * n, "qp")  # dense rows
    assert solve_qp(t(Pd), t(qd), t(Gd), t(hd)).backend == "fast"


def test_150_variable_qp_fast_and_exact():
    """A dense 150-variable QP with 300 inequalities and 10 equalities stays on the dense
    kernel (dense data) and matches Clarabel called directly."""
    rng = np.random.default_rng(2)
    n, p, m = 150, 300, 10
    M = rng.normal(size=(n, n))
    P = M.T @ M / n + 1e-3 * np.eye(n)
    x = rng.normal(size=n)
    G = rng.normal(size=(p, n))
    h = G @ x + np.abs(rng.normal(size=p)) * (rng.random(p) < 0.5)
    A = rng.normal(size=(m, n))
    b = A @ x
    q = rng.normal(size=n)
    start = time.perf_counter()
    sol = solve_arrays(P, q[None], G, h[None], A=A, b=b)
    elapsed = time.perf_counter() - start
    assert sol.status[0] == "optimal" and sol.backend[0] == "fast"
    assert elapsed < 1.0
    r = solve_one_clarabel(P, q, G, h, A, b)
    assert r.status == QPStatus.OPTIMAL
    assert documented_kkt_residual(P, q, G, h, sol.z[0], sol.lam[0], A, b, sol.nu[0]) <= KKT_TOL
    np.testing.assert_allclose(sol.z[0], r.z, atol=1e-6)


@pytest.mark.slow
def test_500_variables_under_a_second():
    """500 variables × 400 dense rows: the dense kernel, under a second, exact."""
    rng = np.random.default_rng(3)
    n, p = 500, 400
    M = rng.normal(size=(n, n))
    P = M.T @ M / n + 1e-3 * np.eye(n)
    x = rng.normal(size=n)
    G = rng.normal(size=(p, n))
    h = G @ x + np.abs(rng.normal(size=p)) * (rng.random(p) < 0.5)
    q = rng.normal(size=n)
    solve_arrays(P, q[None], G, h[None])  # warm
    start = time.perf_counter()
    sol = solve_arrays(P, q[None], G, h[None])
    assert time.perf_counter() - start < 1.0
    assert sol.status[0] == "optimal"
    assert documented_kkt_residual(P, q, G, h, sol.z[0], sol.lam[0]) <= KKT_TOL


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 6),
    p=st.integers(1, 10),
    m=st.integers(0, 2),
    n_inf=st.integers(0, 3),
    kind=st.sampled_from(["qp", "lp", "psd"]),
)
def test_property_optimal_means_kkt_verified(seed, n, p, m, n_inf, kind):
    """Random feasible problems with equalities and +inf rows: the status is optimal, the
    documented KKT residual is within tolerance, and the answer matches the checked reference.
    (Derandomised by the ``ci`` profile; a failure prints its reproduction blob.)"""
    rng = np.random.default_rng(seed)
    P, q, G, h = random_problem(rng, n, p, kind)
    m = min(m, n - 1)
    # equalities through a feasible point keep the problem feasible
    A = rng.normal(size=(m, n))
    b = A @ _feasible_point(G, h)
    G = np.vstack([G, rng.normal(size=(n_inf, n))])
    h = np.concatenate([h, np.full(n_inf, np.inf)])
    sol = solve_qp(t(P), t(q), t(G), t(h), t(A), t(b))
    assert sol.status == "optimal", sol.detail
    z, lam, nu = sol.z.numpy(), sol.lam.numpy(), sol.nu.numpy()
    tol = KKT_TOL if sol.backend == "fast" else batch.REFERENCE_KKT_TOL
    assert documented_kkt_residual(P, q, G, h, z, lam, A, b, nu) <= tol
    assert_matches_reference(P, q, G, h, z, lam, A=A, b=b, nu=nu, atol=1e-6)


def _feasible_point(G, h):
    """The minimum-norm point of {G x ≤ h} (Clarabel): min ½‖x‖² s.t. G x ≤ h."""
    r = solve_one_clarabel(np.eye(G.shape[1]), np.zeros(G.shape[1]), G, h)
    assert r.status == QPStatus.OPTIMAL
    return r.z

"""Forward solutions of the fast path against Clarabel, reference problems and infeasibility."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from rfggd_cli.qp import solve_qp
from rfggd_cli.qp.status import QPStatus
from tests import reference
from tests.qp.conftest import assert_matches_reference, cvxpy_clarabel, random_problem

T = torch.float64


def t(a):
    return torch.as_tensor(np.asarray(a), dtype=T)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 8),
    p=st.integers(1, 16),
    kind=st.sampled_from(["qp", "lp", "psd"]),
)
def test_fast_path_matches_clarabel_unbatched(seed, n, p, kind):
    P, q, G, h = random_problem(np.random.default_rng(seed), n, p, kind)
    sol = solve_qp(t(P), t(q), t(G), t(h))
    assert sol.status == "optimal" and bool(sol.feasible)
    assert_matches_reference(P, q, G, h, sol.z.numpy(), sol.lam.numpy())
    # KKT holds exactly for the fast path: stationarity, complementarity, λ ≥ 0
    z, lam = sol.z.numpy(), sol.lam.numpy()
    assert (lam >= 0).all()
    np.testing.assert_allclose(P @ z + q + G.T @ lam, 0.0, atol=1e-9)
    assert (G @ z - h <= 1e-9 * (1 + np.abs(h))).all()


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["qp", "lp", "psd"]))
def test_fast_path_matches_clarabel_batched(seed, kind):
    rng = np.random.default_rng(seed)
    probs = [random_problem(rng, 3, 5, kind) for _ in range(300)]
    P, q, G, h = (t(np.stack([pr[i] for pr in probs])) for i in range(4))
    sol = solve_qp(P, q, G, h)
    assert sol.z.shape == (300, 3) and sol.lam.shape[0] == 300
    assert bool(sol.feasible.all())
    for b in range(0, 300, 37):
        assert_matches_reference(*probs[b], sol.z[b].numpy(), sol.lam[b].numpy())


@pytest.mark.parametrize("make", reference.FEASIBLE, ids=lambda f: f.__name__)
def test_reference_solutions(make):
    r = make()
    sol = solve_qp(t(r.P), t(r.q), t(r.G), t(r.h))
    assert sol.status == "optimal"
    np.testing.assert_allclose(sol.z.numpy(), r.z, atol=1e-12)
    # An interior-point method converges only like √μ where strict complementarity fails, so
    # Clarabel's answer on the weakly active problem is good to ~1e-5, not to its tolerance.
    ref = solve_qp(t(r.P), t(r.q), t(r.G), t(r.h), backend="clarabel")
    assert ref.status == "optimal"
    tol = 1e-4 if r.name == "weakly_active" else 1e-8
    np.testing.assert_allclose(ref.z.numpy(), r.z, atol=tol)


def test_infeasible_flagged_without_disturbing_neighbours():
    good = reference.one_active()
    bad = reference.infeasible_pair()
    # pad the 1-D infeasible pair to the good problem's shape (n = 2, p = 2)
    P = t(np.stack([good.P, np.eye(2), good.P]))
    q = t(np.stack([good.q, np.zeros(2), good.q]))
    Gb = np.array([[1.0, 0.0], [-1.0, 0.0]])
    G = t(np.stack([np.vstack([good.G, [0.0, 0.0]]), Gb, np.vstack([good.G, [0.0, 0.0]])]))
    h = t(np.stack([[1.0, 1.0], bad.h, [1.0, 1.0]]))
    sol = solve_qp(P, q, G, h)
    assert sol.status.tolist() == ["optimal", "infeasible", "optimal"]
    assert sol.feasible.tolist() == [True, False, True]
    assert torch.isnan(sol.z[1]).all()
    np.testing.assert_allclose(sol.z[0].numpy(), good.z, atol=1e-12)
    np.testing.assert_allclose(sol.z[2].numpy(), good.z, atol=1e-12)
    solo = solve_qp(P[0], q[0], G[0], h[0])
    assert torch.equal(solo.z, sol.z[0])


def test_infeasible_lp_and_clarabel_agree():
    r = reference.infeasible_pair()
    for backend in ("fast", "clarabel"):
        sol = solve_qp(t(np.zeros((1, 1))), t([1.0]), t(r.G), t(r.h), backend=backend)
        assert sol.status == "infeasible" and not bool(sol.feasible)


def test_unbounded_lp_reported():
    # min −z s.t. −z ≤ 0: unbounded above
    for backend in ("fast", "clarabel"):
        sol = solve_qp(t([[0.0]]), t([-1.0]), t([[-1.0]]), t([0.0]), backend=backend)
        assert sol.status == "unbounded"
        assert torch.isnan(sol.z).all()


def test_lp_is_solved_exactly_not_regularised():
    r = reference.lp_vertex()
    sol = solve_qp(t(r.P), t(r.q), t(r.G), t(r.h))
    # an exact vertex: the regulariser of the proximal iterations must not move it at all
    assert np.abs(sol.z.numpy() - r.z).max() <= 1e-14


def test_broadcast_shared_P_and_G():
    r = reference.one_active()
    q = t(np.stack([r.q, 2 * r.q]))
    sol = solve_qp(t(r.P), q, t(r.G), t(np.stack([r.h, r.h])))
    assert sol.z.shape == (2, 2)
    np.testing.assert_allclose(sol.z[0].numpy(), r.z, atol=1e-12)


def test_bad_shapes_raise_clear_errors():
    with pytest.raises(ValueError, match="G: expected shape"):
        solve_qp(t(np.eye(2)), t([1.0, 1.0]), t(np.ones((3, 3))), t([1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="backend"):
        solve_qp(t(np.eye(1)), t([1.0]), t([[1.0]]), t([1.0]), backend="osqp")


def test_nonfinite_data_is_failed_not_crash():
    sol = solve_qp(
        t(np.stack([np.eye(1), np.eye(1)])),
        t([[1.0], [float("nan")]]),
        t([[[1.0]], [[1.0]]]),
        t([[1.0], [1.0]]),
    )
    assert sol.status.tolist() == ["optimal", "failed"]


def test_nearly_parallel_active_rows_fall_back_cleanly():
    """n independent active normals plus a nearly parallel violated row: the dual active set
    must not grow past n (it hands the problem to Clarabel instead)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        g = rng.normal(size=2)
        G = np.vstack([g, g + rng.normal(size=2) * 1e-4, rng.normal(size=(2, 2))])
        h = rng.uniform(-0.5, 0.5, size=4)
        P, q = np.eye(2), rng.normal(size=2) * 3
        sol = solve_qp(t(P), t(q), t(G), t(h))
        z_ref, _, status = cvxpy_clarabel(P, q, G, h)
        if status == "optimal":
            assert sol.status == "optimal"
            np.testing.assert_allclose(sol.z.numpy(), z_ref, atol=1e-6)
        else:
            assert sol.status == "infeasible"


def test_a_batch_in_threads_is_the_serial_batch_bit_for_bit():
    """A large batch is cut into slices solved in threads (the kernel releases the GIL): the
    same answers as one serial pass, NaNs where they are, the proximal-point problems (PSD P,
    solved after the threads by their own kernel) and infeasible ones included."""
    from rfggd_cli.qp import _kernels

    rng = np.random.default_rng(11)
    B, n, p = 700, 3, 6
    M = rng.standard_normal((B, n, n))
    P = M @ M.transpose(0, 2, 1)
    P[::4] = 0.0  # LPs: the proximal-point kernel
    P[1::4] = M[1::4, :, :1] @ M[1::4, :, :1].transpose(0, 2, 1)  # rank one
    q = rng.standard_normal((B, n))
    G = np.concatenate([np.eye(n), -np.eye(n)])[None] + 0.3 * rng.standard_normal((B, p, n))
    h = rng.uniform(-0.5, 2.0, (B, p))
    A, b = rng.standard_normal((B, 1, n)), rng.standard_normal((B, 1))

    def solve(workers: int) -> tuple[np.ndarray, ...]:
        out = (np.empty((B, n)), np.empty((B, p)), np.empty((B, 1)), np.zeros((B, p), bool),
               np.empty(B, np.int8), np.empty(B, np.int8))  # fmt: skip
        bad = _kernels.solve_into((P, q, G, h, A, b, *out), 200, 1e-9, workers)
        return (*out, np.array(bad))

    serial, threaded = solve(1), solve(2)
    for one, other in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(one, other)
    status = serial[4]
    assert not (status == _kernels.PROXIMAL).any()
    optimal, infeasible = status == QPStatus.OPTIMAL, status == QPStatus.INFEASIBLE
    assert optimal[::4].sum() > 20 and optimal[1::4].sum() > 20 and infeasible.sum() > 20

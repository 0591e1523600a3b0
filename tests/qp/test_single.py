"""The single-problem QP entry (rfggd_cli.qp.single) gives solve_arrays' answers bit for bit:
strictly convex and PSD (LP) costs, one and several variables, feasible and infeasible, and
what the kernel does not settle goes the batch's way (Clarabel)."""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.qp import _kernels, single
from rfggd_cli.qp.batch import solve_arrays
from rfggd_cli.qp.single import SingleQP, solve_single
from rfggd_cli.qp.status import QPStatus


def problems(seed: int, count: int = 60):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n, p = int(rng.integers(1, 5)), int(rng.integers(1, 7))
        M = rng.normal(size=(n, n))
        P = M @ M.T + 0.1 * np.eye(n) if rng.random() < 0.7 else np.zeros((n, n))
        q = rng.normal(size=n)
        G = rng.normal(size=(p, n))
        h = rng.normal(size=p) + (0.5 if rng.random() < 0.8 else -2.0)
        yield P, q, G, h


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_single_problems_are_solve_arrays_bit_for_bit(seed):
    statuses = set()
    for P, q, G, h in problems(seed):
        ref = solve_arrays(P, q[None], G[None], h[None])
        z, lam, status, active = solve_single(P, q, G, h)
        assert status == ref.codes[0]
        statuses.add(int(status))
        np.testing.assert_array_equal(z, ref.z[0])
        np.testing.assert_array_equal(lam, ref.lam[0])
        np.testing.assert_array_equal(active, ref.active[0])
    assert int(QPStatus.OPTIMAL) in statuses


def test_one_solver_serves_many_problems_of_one_shape():
    rng = np.random.default_rng(3)
    P = np.diag([2.0, 200.0])
    solver = SingleQP(P, 4)
    for _ in range(50):
        q, G, h = rng.normal(size=2), rng.normal(size=(4, 2)), rng.normal(size=4) + 1.0
        ref = solve_arrays(P, q[None], G[None], h[None])
        z, lam, status, active = solver.solve(q, G, h)
        assert status == ref.codes[0]
        np.testing.assert_array_equal(z, ref.z[0])
        np.testing.assert_array_equal(lam, ref.lam[0])
        np.testing.assert_array_equal(active, ref.active[0])


def test_what_the_kernel_does_not_settle_goes_the_batch_way(monkeypatch):
    """A kernel verdict 'not converged' sends the problem to solve_batch, whose answer (its own
    kernel, then Clarabel if needed) is solve_arrays'."""
    P, q = np.eye(2), np.array([1.0, -1.0])
    G, h = np.array([[1.0, 1.0], [-1.0, 0.0]]), np.array([0.5, 0.2])
    ref = solve_arrays(P, q[None], G[None], h[None])
    calls = []

    def not_settled(*arrays):
        calls.append(1)
        arrays[10][:], arrays[11][:] = QPStatus.FAILED, _kernels.D_NOT_CONVERGED  # status, detail
        return 1

    monkeypatch.setattr(single._kernels, "_solve_range", not_settled)
    z, lam, status, _ = solve_single(P, q, G, h)
    assert calls and status == ref.codes[0] == QPStatus.OPTIMAL
    np.testing.assert_array_equal(z, ref.z[0])
    np.testing.assert_array_equal(lam, ref.lam[0])

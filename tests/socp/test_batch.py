"""A batch of SOCPs of one shape: the compiled interior point method and its Clarabel fallback."""

from __future__ import annotations

import numpy as np

from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp import NormCone, socp_from_rows, solve_socp
from rfggd_cli.socp.batch import CLARABEL, COMPILED, solve_socp_batch


def _batch(B: int, seed: int):
    """B problems of one shape (n = 3, two rows, a disc bound on (z₀, z₁), a cone of size 3):
    a CBF controller's with a norm-bounded input; every fifth made infeasible (h₀ = −50 with
    row 0 = z₀ against the disc of radius 1)."""
    rng = np.random.default_rng(seed)
    P = np.diag([1.0, 1.0, 100.0])
    problems = []
    for i in range(B):
        q = np.concatenate([rng.normal(size=2) * 3.0, [0.0]])
        G = np.vstack([[1.0, 0.0, 0.0], rng.normal(size=3)])
        h = np.array([-50.0 if i % 5 == 4 else 2.0, rng.uniform(0.1, 1.0)])
        disc = NormCone(np.array([[1.0, 0, 0], [0, 1.0, 0]]), np.zeros(2), np.zeros(3), 1.0)
        tilted = NormCone(rng.normal(size=(2, 3)) * 0.3, rng.normal(size=2) * 0.1,
                          rng.normal(size=3) * 0.1, 1.0)  # fmt: skip
        problems.append(socp_from_rows(P, q, G, h, [disc, tilted]))
    stack = [np.stack([getattr(p, f) for p in problems]) for f in ("q", "A", "b")]
    return P, problems, stack


def test_a_batch_gives_each_problems_own_answer():
    P, problems, (q, A, b) = _batch(200, 0)
    out = solve_socp_batch(P, q, A, b, problems[0].dims)
    for i, prob in enumerate(problems):
        one = solve_socp(prob)
        assert out.status[i] == one.status and out.certified[i], i
        if one.status == QPStatus.OPTIMAL:
            assert out.path[i] == COMPILED, i
            np.testing.assert_allclose(out.z[i], one.z, atol=1e-9)
            np.testing.assert_allclose(out.y[i], one.y, atol=1e-8)
        else:  # no certificate from the interior point method: Clarabel's
            assert one.status == QPStatus.INFEASIBLE and out.path[i] == CLARABEL
            np.testing.assert_allclose(out.y[i], one.y, atol=1e-12)
    assert (out.status == QPStatus.INFEASIBLE).sum() == 40


def test_p_per_problem_or_shared_and_bad_data_fail_alone():
    P, problems, (q, A, b) = _batch(10, 1)
    shared = solve_socp_batch(P, q, A, b, problems[0].dims)
    each = solve_socp_batch(np.repeat(P[None], 10, 0), q, A, b, problems[0].dims)
    np.testing.assert_array_equal(shared.z, each.z)
    q = q.copy()
    q[2, 0] = np.nan
    out = solve_socp_batch(P, q, A, b, problems[0].dims)
    assert out.status[2] == QPStatus.FAILED and out.path[2] == CLARABEL
    others = np.arange(10) != 2
    np.testing.assert_array_equal(out.z[others], shared.z[others])

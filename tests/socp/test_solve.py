"""SOCP solutions against an independent cvxpy + Clarabel solve, and infeasibility certificates.

Each problem is solved twice: by :func:`rfggd_cli.socp.solve_socp` (standard form, Clarabel,
Newton polish) and by cvxpy's own canonicalisation of the rows, refined on the active
constraints' Lagrangian (tests/socp/problems.py). One in five problems is made infeasible by
two disjoint balls; both must say so, and the certificate is checked here from the rows.
"""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp import ConeDims, NormCone, socp_from_rows, solve_socp
from rfggd_cli.socp.batch import COMPILED, solve_socp_batch
from rfggd_cli.socp.cones import arrow, jordan, violation
from tests.socp.problems import RowProblem, random_problem, reference_solution


def certificate_holds(rp: RowProblem, y: np.ndarray) -> bool:
    """y = (y_lin ≥ 0, (t_j, w_j) with ‖w_j‖ ≤ t_j): Σ over rows of y·(row) = 0 and the right-hand
    sides' combination < 0, written from the rows (no standard form)."""
    p, n = rp.h.size, rp.q.size
    lin, rest = y[:p], y[p:]
    combo = rp.G.T @ lin if p else np.zeros(n)
    rhs = float(rp.h @ lin) if p else 0.0
    ok = bool((lin >= -1e-9).all())
    for c in rp.cones:
        k = c.g.size + 1
        t, w = rest[0], rest[1:k]
        rest = rest[k:]
        ok &= bool(np.linalg.norm(w) <= t + 1e-9)
        # the cone row (c ᵀz + d, F z + g) ∈ Q paired with (t, w): t(cᵀz + d) + wᵀ(F z + g) ≥ 0
        combo = combo - t * c.c - c.F.T @ w
        rhs += t * c.d + w @ c.g
    return ok and bool(np.abs(combo).max() <= 1e-9 * (1 + np.abs(y).max())) and rhs < 0


def compare(seed: int, count: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    worst, refined, infeasible, failed, compiled = 0.0, 0, 0, 0, 0
    for i in range(count):
        rp = random_problem(rng, infeasible=i % 5 == 4)
        prob = socp_from_rows(rp.P, rp.q, rp.G, rp.h, rp.cones)
        sol = solve_socp(prob)
        fast = solve_socp_batch(prob.P, prob.q[None], prob.A[None], prob.b[None], prob.dims)
        compiled += int(fast.path[0] == COMPILED)
        assert fast.status[0] == sol.status and fast.certified[0], (i, fast.path[0])
        ref = reference_solution(rp)
        if i % 5 == 4:
            # infeasible by construction (two disjoint balls); cvxpy may call it "inaccurate"
            assert ref.status in ("infeasible", "infeasible_inaccurate"), (i, ref.status)
            assert sol.status == QPStatus.INFEASIBLE and sol.certified, (i, sol.raw)
            assert certificate_holds(rp, sol.y), i
            infeasible += 1
            continue
        assert sol.status == QPStatus.OPTIMAL and sol.certified, (i, sol.raw, sol.residual)
        if ref.z is None:  # no cvxpy solver settled it (1 in 10⁴ here): ours is certified
            failed += 1
            continue
        objective = 0.5 * sol.z @ rp.P @ sol.z + rp.q @ sol.z
        # never worse than the reference; where it could not be refined (cvxpy "optimal
        # inaccurate", a cone at its apex) it is only as good as its own tolerance
        assert objective <= ref.objective + 1e-9 * (1 + abs(ref.objective)), i
        assert abs(objective - ref.objective) <= 1e-6 * (1 + abs(ref.objective)), i
        if ref.refined:
            refined += 1
            err = np.abs(sol.z - ref.z).max() / (1 + np.abs(ref.z).max())
            err_fast = np.abs(fast.z[0] - ref.z).max() / (1 + np.abs(ref.z).max())
            assert err <= 1e-7 and err_fast <= 1e-7, (i, err, err_fast)
            worst = max(worst, err, err_fast)
    feasible = count - infeasible
    assert refined >= 0.97 * feasible and failed <= count // 2000, (refined, feasible, failed)
    assert compiled >= 0.95 * feasible, (compiled, feasible)  # the compiled path serves
    return {"worst": worst, "refined": refined, "feasible": feasible, "infeasible": infeasible,
            "reference_failed": failed, "compiled": compiled}  # fmt: skip


def test_random_socps_match_cvxpy():
    out = compare(seed=0, count=150)
    assert out["infeasible"] == 30 and out["worst"] <= 1e-7


@pytest.mark.slow
def test_ten_thousand_random_socps_match_cvxpy():
    out = compare(seed=1, count=10_000)
    assert out["infeasible"] == 2000


def test_projection_onto_a_ball_by_hand():
    """min ½‖z − p‖² s.t. ‖z‖ ≤ r: z = r p/‖p‖ when ‖p‖ > r, dual of the cone (‖p‖ − r)(1, −p̂)."""
    p, r = np.array([1.0, 2.0, -0.5]), 0.7
    prob = socp_from_rows(
        np.eye(3),
        -p,
        np.zeros((0, 3)),
        np.zeros(0),
        [NormCone(np.eye(3), np.zeros(3), np.zeros(3), r)],
    )
    sol = solve_socp(prob)
    pn = np.linalg.norm(p)
    np.testing.assert_allclose(sol.z, r * p / pn, atol=1e-13)
    np.testing.assert_allclose(sol.y, (pn - r) * np.concatenate([[1.0], -p / pn]), atol=1e-12)
    assert sol.residual <= 1e-14


def test_polish_removes_the_interior_points_angle_error():
    """A cone active with slack and dual on the boundary: Clarabel's answer satisfies s ∘ y = 0 to
    ~1e-7 only; the polished one to 1e-14."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        rp = random_problem(rng)
        prob = socp_from_rows(rp.P, rp.q, rp.G, rp.h, rp.cones)
        sol = solve_socp(prob)
        assert np.abs(jordan(sol.s, sol.y, prob.dims)).max() <= 1e-13
        assert max(violation(sol.s, prob.dims), violation(sol.y, prob.dims)) <= 1e-13


def test_the_arrow_matrix_is_the_jordan_product():
    dims = ConeDims(2, (3, 2))
    x, y = np.arange(1.0, 8.0), np.array([0.5, -1.0, 2.0, 0.3, -0.4, 1.0, 0.2])
    expected = np.concatenate(
        [
            x[:2] * y[:2],
            [x[2:5] @ y[2:5]],
            x[2] * y[3:5] + y[2] * x[3:5],
            [x[5:] @ y[5:]],
            [x[5] * y[6] + y[5] * x[6]],
        ]
    )
    np.testing.assert_allclose(arrow(x, dims) @ y, expected, atol=1e-15)
    np.testing.assert_allclose(jordan(x, y, dims), jordan(y, x, dims), atol=1e-15)


def test_rows_with_infinite_h_are_no_rows_and_nan_data_fails():
    G, h = np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([np.inf, 0.5])
    cone = NormCone(np.eye(2), np.zeros(2), np.zeros(2), 2.0)
    prob = socp_from_rows(np.eye(2), np.array([-3.0, -3.0]), G, h, [cone])
    assert prob.dims == ConeDims(1, (3,)) and prob.kept.tolist() == [1]
    sol = solve_socp(prob)
    assert sol.status == QPStatus.OPTIMAL and sol.z[1] == pytest.approx(0.5, abs=1e-12)
    bad = socp_from_rows(np.eye(2), np.array([np.nan, 0.0]), G, h, [cone])
    assert solve_socp(bad).status == QPStatus.FAILED

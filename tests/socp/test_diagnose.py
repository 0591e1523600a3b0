"""The minimum-slack program of SOCP rows: hand-derived cases, cvxpy, and its envelope."""

from __future__ import annotations

import dataclasses
import warnings

import cvxpy as cp
import numpy as np

from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp import NormCone
from rfggd_cli.socp.diagnose import diagnose_socp
from tests.socp.problems import random_problem

BALL_A = NormCone(np.eye(2), np.zeros(2), np.zeros(2), 1.0)  # ‖z‖ ≤ 1
BALL_B = NormCone(np.eye(2), -np.array([3.0, 0.0]), np.zeros(2), 1.0)  # ‖z − (3, 0)‖ ≤ 1


def test_two_disjoint_discs_share_the_gap():
    """Centres 3 apart, radii 1: by symmetry t₁ = t₂ = (3 − 2)/2, z* the midpoint."""
    d = diagnose_socp(np.zeros((0, 2)), np.zeros(0), [BALL_A, BALL_B])
    np.testing.assert_allclose(d.cone_slacks, [0.5, 0.5], atol=1e-10)
    np.testing.assert_allclose(d.z, [1.5, 0.0], atol=1e-10)
    assert d.cone_limiting.all() and abs(d.value - 0.5) < 1e-10


def test_a_disc_against_a_half_plane():
    """‖z‖ ≤ 1 and z₁ ≥ 2: on the axis, min (x − 1)² + (2 − x)² at x = 1.5, s = t = 0.5."""
    d = diagnose_socp(np.array([[-1.0, 0.0]]), np.array([-2.0]), [BALL_A])
    np.testing.assert_allclose([d.slacks[0], d.cone_slacks[0]], [0.5, 0.5], atol=1e-10)
    assert d.limiting.tolist() == [True] and d.cone_limiting.tolist() == [True]


def test_feasible_rows_have_no_slack_and_infinite_rows_are_handled():
    G = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    h = np.array([0.5, np.inf, -np.inf])
    d = diagnose_socp(G, h, [BALL_A])
    assert (
        d.slacks[1] == 0.0 and d.slacks[2] == np.inf and d.limiting.tolist() == [False, False, True]
    )
    assert d.cone_slacks[0] <= 1e-9 and not d.cone_limiting.any() and d.status == QPStatus.OPTIMAL
    assert diagnose_socp(np.array([[np.nan, 0.0]]), np.array([1.0]), []).status != QPStatus.OPTIMAL


def _cvxpy_slacks(rp) -> tuple[np.ndarray, np.ndarray, float]:
    n, p, N = rp.q.size, rp.h.size, len(rp.cones)
    z, s, t = cp.Variable(n), cp.Variable(p), cp.Variable(N)
    cons = [t >= 0] + ([rp.G @ z <= rp.h + s, s >= 0] if p else [])
    cons += [cp.norm(c.F @ z + c.g) <= c.c @ z + c.d + t[j] for j, c in enumerate(rp.cones)]
    # ‖(s, t)‖₂, the same minimiser as Σ s² + Σ t², whose canonical form cvxpy solves ~1e-5 off
    obj = cp.norm(cp.hstack([s, t]) if p else t)
    problem = cp.Problem(cp.Minimize(obj), cons)
    with warnings.catch_warnings():  # "solution may be inaccurate": compared to 1e-5 below
        warnings.simplefilter("ignore", UserWarning)
        problem.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return (
        (np.asarray(s.value) if p else np.zeros(0)),
        np.asarray(t.value),
        float(problem.value) ** 2,
    )


def test_slacks_against_cvxpy_on_random_infeasible_rows():
    """Slacks to 1e-5 (a cone with slack and dual on the boundary leaves an interior point
    ~√gap off, tests/socp/test_solve.py; cvxpy's own are up to 6e-6 off), the value to 1e-9."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        rp = random_problem(rng, infeasible=True)
        d = diagnose_socp(rp.G, rp.h, rp.cones)
        s, t, value = _cvxpy_slacks(rp)
        assert d.status == QPStatus.OPTIMAL and d.value > 1e-6
        assert abs(d.value - value) <= 1e-9 * (1 + value), (d.value, value)
        np.testing.assert_allclose(d.slacks, np.maximum(s, 0), atol=1e-5)
        np.testing.assert_allclose(d.cone_slacks, np.maximum(t, 0), atol=1e-5)
        assert d.cone_limiting[-2:].any()  # one of the two disjoint balls at least


def _value_with(rp, j: int, field: str, value) -> float:
    """V of ``rp``'s rows with field ``field`` of its cone j replaced by ``value``."""
    cones = list(rp.cones)
    cones[j] = dataclasses.replace(cones[j], **{field: float(value) if field == "d" else value})
    return diagnose_socp(rp.G, rp.h, cones).value


def test_the_value_moves_as_the_envelope_theorem_says():
    """∂V/∂h_i = −2 s*_i, ∂V/∂d_j = −2 t*_j, ∂V/∂g_j = 2 t*_j w_j/‖w_j‖, against differences."""
    rng = np.random.default_rng(12)
    eps = 1e-6
    for _ in range(15):
        rp = random_problem(rng, infeasible=True)
        d = diagnose_socp(rp.G, rp.h, rp.cones)
        if rp.h.size:
            dh = rng.normal(size=rp.h.size)
            plus = diagnose_socp(rp.G, rp.h + eps * dh, rp.cones).value
            minus = diagnose_socp(rp.G, rp.h - eps * dh, rp.cones).value
            fd = (plus - minus) / (2 * eps)
            assert abs(fd - (-2 * d.slacks @ dh)) <= 1e-5 * (1 + abs(fd))
        j = len(rp.cones) - 1  # one of the disjoint balls: limiting
        cone = rp.cones[j]
        w = cone.F @ d.z + cone.g
        t_j = d.cone_slacks[j]
        for field, analytic in (("d", -2 * t_j), ("g", 2 * t_j * w / np.linalg.norm(w))):
            value = np.asarray(getattr(cone, field), dtype=float)
            step = rng.normal(size=value.shape)
            plus = _value_with(rp, j, field, value + eps * step)
            minus = _value_with(rp, j, field, value - eps * step)
            fd = (plus - minus) / (2 * eps)
            assert abs(fd - float(np.sum(analytic * step))) <= 1e-5 * (1 + abs(fd)), field

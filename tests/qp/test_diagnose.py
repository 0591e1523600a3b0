"""Minimum-slack diagnosis of infeasible constraint sets (paper Case 2)."""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest
import torch

from rfggd_cli.qp import diagnose_infeasibility, limiting_constraints
from rfggd_cli.qp.batch import solve_batch
from rfggd_cli.qp.diagnose import diagnose_arrays, one_variable_slacks, slack_problem
from tests import reference

T = torch.float64


def test_infeasible_pair_slacks_closed_form():
    r = reference.infeasible_pair()
    d = diagnose_infeasibility(torch.tensor(r.G, dtype=T), torch.tensor(r.h, dtype=T))
    np.testing.assert_allclose(d.slacks.numpy(), r.slacks, atol=1e-10)
    assert d.limiting.tolist() == [True, True]


def test_batched_diagnosis_singles_out_the_limiting_constraint():
    # 1) z ≤ 0, z ≥ 1 (both limiting); 2) feasible; 3) z ≤ 0, z ≥ 2, z ≤ 5 (the third is not)
    G = torch.tensor(
        [[[1.0], [-1.0], [0.0]], [[1.0], [-1.0], [0.0]], [[1.0], [-1.0], [1.0]]], dtype=T
    )
    h = torch.tensor([[0.0, -1.0, 1.0], [1.0, 0.0, 1.0], [0.0, -2.0, 5.0]], dtype=T)
    d = diagnose_infeasibility(G, h)
    np.testing.assert_allclose(
        d.slacks.numpy(), [[0.5, 0.5, 0], [0, 0, 0], [1.0, 1.0, 0]], atol=1e-10
    )
    idx = limiting_constraints(G, h)
    assert [list(i) for i in idx] == [[0, 1], [], [0, 1]]


def test_weighted_slacks_match_clarabel_reference():
    rng = np.random.default_rng(4)
    G = torch.tensor(rng.normal(size=(20, 6, 2)), dtype=T)
    h = torch.tensor(rng.normal(size=(20, 6)) - 1.0, dtype=T)
    fast = diagnose_infeasibility(G, h)
    ref = diagnose_infeasibility(G, h, backend="clarabel")
    # The optimal value is what an interior point gets right at these degenerate optima (many z,
    # weakly active s ≥ 0); slacks themselves are compared through their defining identity.
    np.testing.assert_allclose(
        (fast.slacks**2).sum(1).numpy(), (ref.slacks**2).sum(1).numpy(), atol=1e-8
    )
    resid = torch.clamp(torch.einsum("bpn,bn->bp", G, fast.z) - h, min=0.0)
    np.testing.assert_allclose(fast.slacks.numpy(), resid.numpy(), atol=1e-10)
    assert fast.limiting.any(dim=1).sum() >= 5  # the sample does contain infeasible sets


# --------------------------------------------------------------------------------------------
# One variable, no equalities: the exact solver (rfggd_cli.qp.diagnose.one_variable_slacks)
# --------------------------------------------------------------------------------------------


def slacks_1d(g, h):
    """(z*, s*, status) of one_variable_slacks for unbatched rows g (p,), h (p,)."""
    w, status = one_variable_slacks(np.array([g], dtype=float), np.array([h], dtype=float))
    return w[0, 0], w[0, 1:], str(status[0])


def test_one_variable_slacks_hand_derived():
    # −z ≤ −0.4, z ≤ 0.3: z* = 0.35, both slacks −(h₁ + h₂)/2 (rounded once, no cancellation)
    z, s, status = slacks_1d([-1.0, 1.0], [-0.4, 0.3])
    assert (z, status) == (0.35, "optimal")
    assert s.tolist() == [-(-0.4 + 0.3) / 2] * 2
    # z ≤ 0, 2z ≤ 0, −z ≤ −3, z ≤ 5: on (0, 3) φ = z + 4z + (z − 3) = 6z − 3, z* = ½,
    # s = (½, 1, 5/2, 0); the last row does not limit
    z, s, _ = slacks_1d([1.0, 2.0, -1.0, 1.0], [0.0, 0.0, -3.0, 5.0])
    assert z == 0.5
    np.testing.assert_allclose(s, [0.5, 1.0, 2.5, 0.0], rtol=1e-15, atol=0)
    # feasible rows: every z of [lo, hi] is a minimiser, z* the one of least norm
    assert slacks_1d([1.0, -1.0], [1.0, 0.0])[0] == 0.0  # [0, 1]
    assert slacks_1d([1.0, -1.0], [5.0, -2.0])[0] == 2.0  # [2, 5]
    assert slacks_1d([1.0], [-3.0])[0] == -3.0  # (−∞, −3]
    # a row 0·z ≤ −2 needs s = 2 wherever z is; h = +∞ is no row; no row leaves z* = 0
    z, s, _ = slacks_1d([0.0, 1.0, -1.0, 3.0], [-2.0, 5.0, -2.0, np.inf])
    assert (z, s.tolist()) == (2.0, [2.0, 0.0, 0.0, 0.0])
    assert slacks_1d([0.0], [np.inf])[0] == 0.0
    # data the QP kernel reports as failed: failed, NaN
    for g, h in (([np.inf, 1.0], [0.0, 1.0]), ([np.nan, 1.0], [0.0, 1.0]), ([1.0], [np.nan])):
        z, s, status = slacks_1d(g, h)
        assert status == "failed" and np.isnan(z) and np.isnan(s).all()


@pytest.mark.parametrize("scale", [1e155, 1e-170, 1e-300, 3.0])
def test_one_variable_slacks_do_not_depend_on_the_scale_of_g(scale):
    """Rows scaled by any factor (g² under- or overflows from 1e±155 on) describe the same
    slacks, with z* scaled by 1/scale: z ≤ 0, z ≥ 1 (s = ½, ½) and 0 ≤ −1 (s = 1). No warning
    escapes (the module's warnings filter turns them into errors)."""
    g = np.array([[1.0, -1.0, 0.0]]) * scale
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w, status = one_variable_slacks(g, np.array([[0.0, -1.0, -1.0]]))
    assert status.tolist() == ["optimal"]
    np.testing.assert_allclose(w[0, 1:], [0.5, 0.5, 1.0], rtol=1e-15)
    np.testing.assert_allclose(w[0, 0] * scale, 0.5, rtol=1e-15)
    d = diagnose_arrays(g[0, :2, None], np.array([0.0, -1.0]))
    assert d.limiting.tolist() == [True, True]


def test_one_variable_slacks_beyond_float64_are_failed_not_wrong():
    """Slacks of 1.7e308 + 1.7e308 overflow: ``failed`` with NaN, never an ``optimal`` guess."""
    w, status = one_variable_slacks(np.array([[1.0, -1.0]]), np.array([[-1.7e308, -1.7e308]]))
    assert status.tolist() == ["failed"] and np.isnan(w).all()


def test_diagnosis_of_one_variable_marks_infinite_and_limiting_rows():
    """Through diagnose_arrays: h = −∞ needs s = +∞ and limits; z ≤ 0, z ≥ 1 limit with ½."""
    G = np.array([[1.0], [-1.0], [1.0], [1.0]])
    d = diagnose_arrays(G, np.array([0.0, -1.0, 4.0, -np.inf]))
    assert d.slacks.tolist() == [0.5, 0.5, 0.0, np.inf]
    assert d.limiting.tolist() == [True, True, False, True]
    assert (d.z.tolist(), d.status) == ([0.5], "optimal")


def awkward_rows(rng, B, p):
    """Rows of one variable with ties, unit rows (RFGGD normalises them), zero rows and +∞."""
    g = rng.normal(size=(B, p)) * (rng.random((B, p)) > 0.2)
    g = np.where(rng.random((B, p)) < 0.3, np.sign(g), g)
    h = 3.0 * rng.normal(size=(B, p))
    h[:, -1] = np.where(rng.random(B) < 0.2, h[:, 0], h[:, -1])  # equal rows
    h = np.where(rng.random((B, p)) < 0.05, np.inf, h)
    return g, h


@pytest.mark.parametrize("p", [1, 2, 3, 6])
def test_one_variable_slacks_agree_with_the_qp_of_the_slack_problem(p):
    """Against the QP kernel solving the (1 + p)-variable slack problem: the slacks agree to
    1e-12; z* too where it is unique (crossed rows), elsewhere it is the point of least norm
    of [lo, hi]. Where it is unique, the optimal value agrees with Clarabel's."""
    g, h = awkward_rows(np.random.default_rng(p), 400, p)
    w, _ = one_variable_slacks(g, h)
    problem = slack_problem(g[:, :, None], h, np.zeros((400, 0, 1)), np.zeros((400, 0)))
    arrays = [np.ascontiguousarray(a) for a in problem]
    qp = solve_batch(*arrays)
    qp_slacks = np.where(h == np.inf, 0.0, np.maximum(qp.z[:, 1:], 0.0))
    scale = 1.0 + np.abs(np.where(np.isfinite(h), h, 0.0)).max(axis=1)
    assert (np.abs(w[:, 1:] - qp_slacks).max(axis=1) <= 1e-12 * scale).all()
    with np.errstate(divide="ignore", invalid="ignore"):
        c = h / g
    live = (g != 0) & np.isfinite(h)
    lo = np.where(live & (g < 0), c, -np.inf).max(axis=1)
    hi = np.where(live & (g > 0), c, np.inf).min(axis=1)
    crossed = lo > hi
    assert (crossed.sum() > 50 or p == 1) and (~crossed).sum() > 50  # both kinds are here
    z = w[:, 0]
    assert (np.abs(z - qp.z[:, 0])[crossed] <= 1e-12 * scale[crossed]).all()
    assert (z[~crossed] == np.clip(0.0, lo, hi)[~crossed]).all()
    # Clarabel where the optimum is unique (an unbounded optimal set can defeat it)
    reference = solve_batch(*arrays, backend="clarabel")
    solved = crossed & (reference.status == "optimal")
    assert solved.sum() == crossed.sum()
    reference_value = (np.where(h < np.inf, reference.z[:, 1:], 0.0) ** 2).sum(axis=1)
    np.testing.assert_allclose(
        (w[solved, 1:] ** 2).sum(axis=1), reference_value[solved], rtol=1e-7, atol=1e-8
    )


def test_one_variable_slacks_are_accurate_to_rounding():
    """Crossed rows: the slacks against exact rational arithmetic (z* = Σ_J g h / Σ_J g²)
    within 1e-15 of max |h|."""
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(200):
        p = int(rng.integers(2, 6))
        g, h = rng.normal(size=p), rng.normal(size=p)
        g = np.sign(g) if rng.random() < 0.5 else g
        if not max(h[g < 0] / g[g < 0], default=-np.inf) > min(h[g > 0] / g[g > 0], default=np.inf):
            continue
        z, s, _ = slacks_1d(g, h)
        gs, hs = [Fraction(float(x)) for x in g], [Fraction(float(x)) for x in h]
        rows = [j for j in range(p) if gs[j] * Fraction(z) > hs[j]]
        exact_z = sum(gs[j] * hs[j] for j in rows) / sum(gs[j] ** 2 for j in rows)
        exact = [max(gs[j] * exact_z - hs[j], Fraction(0)) for j in range(p)]
        error = max(abs(Fraction(float(s[j])) - exact[j]) for j in range(p))
        assert float(error) <= 1e-15 * np.abs(h).max()
        checked += 1
    assert checked > 50


def test_a_car_run_needs_no_numba_and_writes_what_a_process_with_the_kernel_writes(tmp_path):
    """A fresh ``rfggd run configs/car.yaml`` never imports numba (its QPs by the closed form,
    its diagnosis by the exact solver) and writes the CSVs of this process, whose QPs the
    kernel solved."""
    from rfggd_cli.config import load_config
    from rfggd_cli.experiment import run_experiment
    from rfggd_cli.qp import _kernels  # noqa: F401 (this process: the kernel)
    from tests.paths import CONFIGS, run_python

    run_experiment(load_config(CONFIGS / "car.yaml"), out_dir=tmp_path / "kernel")
    res = run_python(
        "import atexit, sys\n"
        "from rfggd_cli.cli import main\n"
        "atexit.register(lambda: print('numba' in sys.modules))\n"
        f"sys.argv = ['rfggd', 'run', {str(CONFIGS / 'car.yaml')!r}, '-q', "
        f"'--out', {str(tmp_path / 'fresh')!r}]\n"
        "main()\n"
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"
    for name in ("iterations.csv", "trajectory.csv", "heatmap.csv"):
        fresh, kernel = tmp_path / "fresh" / name, tmp_path / "kernel" / name
        assert fresh.read_bytes() == kernel.read_bytes(), name

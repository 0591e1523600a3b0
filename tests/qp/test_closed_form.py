"""The NumPy closed form for one variable and no equalities (:mod:`rfggd_cli.qp._closed_form`)
gives the compiled kernel's answers bit for bit, for every status and on awkward data
(ties, zero rows, ±∞ and NaN bounds, LPs, nonconvex and overflowing P), and hand-derived
answers on small problems; the batched entry point uses it without importing numba."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rfggd_cli.qp import _closed_form, _kernels, batch
from rfggd_cli.qp.batch import solve_arrays
from rfggd_cli.qp.status import QPDetail, QPStatus
from tests.paths import run_python


def awkward_batch(rng: np.random.Generator, B: int, p: int):
    """(B,1,1), (B,1), (B,p,1), (B,p) data mixing ordinary values with the cases that steer
    the closed form: zero and tiny rows, repeated bounds, ±∞ and NaN, P = 0 and P < 0."""
    P = rng.choice(
        [0.0, 1.0, 2.5, 1e-12, -1.0, 1e308, np.inf],
        size=B,
        p=[0.3, 0.3, 0.2, 0.1, 0.04, 0.04, 0.02],
    )
    P = (P * rng.uniform(0.5, 1.0, size=B))[:, None, None]  # 1e308 stays finite
    q = rng.normal(size=(B, 1)) * rng.choice([0.0, 1.0, 1e3], size=(B, 1), p=[0.2, 0.7, 0.1])
    q[rng.random((B, 1)) < 0.01] = np.nan
    q[rng.random((B, 1)) < 0.01] = np.inf
    g = rng.normal(size=(B, p)) * rng.choice(
        [0.0, 1.0, 1e-9, 1e6], size=(B, p), p=[0.2, 0.6, 0.1, 0.1]
    )
    g[rng.random((B, p)) < 0.005] = np.nan
    g[rng.random((B, p)) < 0.005] = -np.inf
    h = rng.normal(size=(B, p)) * rng.choice([0.0, 1.0, 1e4], size=(B, p), p=[0.15, 0.75, 0.1])
    h[rng.random((B, p)) < 0.1] = np.inf
    h[rng.random((B, p)) < 0.01] = -np.inf
    h[rng.random((B, p)) < 0.01] = np.nan
    tie = rng.random(B) < 0.1  # two rows with the same bound
    if p > 1:
        g[tie, 1], h[tie, 1] = g[tie, 0], h[tie, 0]
    return P, q, g[:, :, None].copy(), h


def kernel(P, q, G, h):
    B = q.shape[0]
    return _kernels.solve_batch(P, q, G, h, np.zeros((B, 0, 1)), np.zeros((B, 0)))


@pytest.mark.parametrize("p", [1, 2, 3, 6])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_closed_form_is_the_kernel_bit_for_bit(seed, p):
    P, q, G, h = awkward_batch(np.random.default_rng(seed), 4000, p)
    ours, theirs = _closed_form.solve_batch(P, q, G, h), kernel(P, q, G, h)
    names = ("z", "lam", "nu", "act", "status", "detail")
    for name, x, y in zip(names, ours[:6], theirs[:6], strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype, name
        same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else x == y
        if x.dtype.kind == "f":  # the same bits: signed zeros too
            same &= np.signbit(x) == np.signbit(y)
        rows = same.reshape(len(x), -1).all(axis=1)
        assert rows.all(), (name, np.flatnonzero(~rows)[:5])
    assert ours[6] == theirs[6]
    codes = set(ours[4].tolist())  # the batches reach every status
    assert {QPStatus.OPTIMAL, QPStatus.INFEASIBLE, QPStatus.UNBOUNDED, QPStatus.FAILED} <= codes


def test_hand_derived_answers():
    # min ½·2z² − 4z (minimiser 2) on z ≤ 1 (row 0), −z ≤ 5 (row 1), 2z ≤ 2 (row 2, as tight)
    P, q = np.array([[[2.0]]]), np.array([[-4.0]])
    G, h = np.array([[[1.0], [-1.0], [2.0]]]), np.array([[1.0, 5.0, 2.0]])
    z, lam, _, act, status, _, bad = _closed_form.solve_batch(P, q, G, h)
    assert z[0, 0] == 1.0 and bad == 0 and status[0] == QPStatus.OPTIMAL
    # the first of the tightest rows binds: λ₀ = −(2·1 − 4)/1 = 2, the others 0
    assert lam[0].tolist() == [2.0, 0.0, 0.0] and act[0].tolist() == [True, False, False]
    # the minimiser inside the interval: no multiplier
    z, lam, *_ = _closed_form.solve_batch(P, np.array([[-1.0]]), G, h)
    assert z[0, 0] == 0.5 and lam[0].tolist() == [0.0, 0.0, 0.0]
    # an LP pushed down to the lower bound −5 of row 1: λ₁ = −(0 + 1)/(−1) = 1
    z, lam, *_ = _closed_form.solve_batch(np.zeros((1, 1, 1)), np.array([[1.0]]), G, h)
    assert z[0, 0] == -5.0 and lam[0].tolist() == [0.0, 1.0, 0.0]
    # crossing bounds z ≤ 1 and −z ≤ −2 (z ≥ 2): infeasible, with its certificate
    *_, status, detail, bad = _closed_form.solve_batch(
        P, q, np.array([[[1.0], [-1.0]]]), np.array([[1.0, -2.0]])
    )
    assert (status[0], detail[0], bad) == (QPStatus.INFEASIBLE, QPDetail.CERTIFIED, 1)
    # an LP with no bound on its way down: unbounded
    *_, status, detail, _ = _closed_form.solve_batch(
        np.zeros((1, 1, 1)), np.array([[1.0]]), np.array([[[1.0]]]), np.array([[3.0]])
    )
    assert (status[0], detail[0]) == (QPStatus.UNBOUNDED, QPDetail.CERTIFIED)


DISPATCH = """
import json, sys, numpy as np
from rfggd_cli.qp import batch
def solve(B):
    q = np.linspace(-4.0, 4.0, B)[:, None]
    sol = batch.solve_arrays(np.eye(1), q, np.array([[1.0], [-1.0]]), np.tile([1.0, 5.0], (B, 1)))
    return [float(sol.z[0, 0]), "rfggd_cli.qp._kernels" in sys.modules, batch._excess]
batch.KERNEL_START_SECONDS = float(sys.argv[2])
if sys.argv[3] == "kernel":
    from rfggd_cli.qp import _kernels
print(json.dumps([solve(int(B)) for B in sys.argv[1].split(",")]))
"""


def dispatch(sizes: str, start: float = 0.5, loaded: bool = False) -> list:
    res = run_python(DISPATCH, sizes, repr(start), "kernel" if loaded else "-")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def excess(*sizes: int, rows: int = 2) -> float:
    """The closed form's estimated extra time over the kernel for batches of these sizes."""
    per_batch, per_problem, per_row = batch.CLOSED_FORM_EXCESS
    total = 0.0
    for B in sizes:
        total += per_batch + (per_problem + per_row * rows) * B
    return total


def test_which_batches_the_closed_form_serves():
    """Rent or buy: batches of any size are solved without the kernel while their estimated
    extra time stays within the kernel's start-up; the batch that would pass it loads the
    kernel, which then serves everything, as it does in a process that loaded it before.
    z = the minimiser −q = 4 clipped to z ≤ 1 either way."""
    assert dispatch("1,300,10") == [
        [1.0, False, excess(1)],
        [1.0, False, excess(1, 300)],
        [1.0, False, excess(1, 300, 10)],
    ]
    start = excess(300, 300) + 1e-9  # two batches of 300 fit, a third does not
    assert dispatch("300,300,300,1", start=start) == [
        [1.0, False, excess(300)],
        [1.0, False, excess(300, 300)],
        [1.0, True, excess(300, 300)],  # over the start-up: the kernel from now on
        [1.0, True, excess(300, 300)],
    ]
    assert dispatch("1,300", loaded=True) == [[1.0, True, 0.0], [1.0, True, 0.0]]


def test_the_batched_entry_point_gives_the_kernels_answers_for_one_variable():
    P, q, G, h = awkward_batch(np.random.default_rng(9), 500, 3)
    finite = np.isfinite(q[:, 0]) & np.isfinite(G[:, :, 0]).all(axis=1) & ~np.isnan(h).any(axis=1)
    P, q, G, h = P[finite], q[finite], G[finite], h[finite]
    sol = solve_arrays(P, q, G, h)
    z, lam, _, _, status, *_ = kernel(P, q, G, h)
    settled = sol.backend == "fast"  # what the kernel did not settle goes to Clarabel either way
    np.testing.assert_array_equal(sol.z[settled], z[settled])
    np.testing.assert_array_equal(sol.lam[settled], lam[settled])
    np.testing.assert_array_equal(sol.codes[settled], status[settled])


def test_a_car_sweep_without_numba_writes_the_kernels_heatmap(tmp_path):
    """A fresh process sweeping the car (400 cells: its first batch is served by the closed
    form) never imports numba, and its heatmap has the bytes of this process's, whose QPs the
    kernel solved."""
    from rfggd_cli.config import load_config
    from rfggd_cli.qp import _kernels as loaded  # noqa: F401 (this process: the kernel)
    from rfggd_cli.sweep import run_sweep
    from tests.paths import CONFIGS

    axes = ["sweep.axes.a.num=20", "sweep.axes.b.num=20"]
    run_sweep(load_config(CONFIGS / "car.yaml", axes), out_dir=tmp_path / "kernel")
    res = run_python(
        "import sys\n"
        "from rfggd_cli.config import load_config\n"
        "from rfggd_cli.sweep import run_sweep\n"
        f"run_sweep(load_config({str(CONFIGS / 'car.yaml')!r}, {axes!r}), "
        f"out_dir={str(tmp_path / 'fresh')!r})\n"
        "print('numba' in sys.modules)\n"
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"
    fresh, kernel = tmp_path / "fresh" / "heatmap.csv", tmp_path / "kernel" / "heatmap.csv"
    assert fresh.read_bytes() == kernel.read_bytes()

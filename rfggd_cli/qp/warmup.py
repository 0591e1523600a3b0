"""Compile and cache the QP layer's numba kernels once (:mod:`rfggd_cli.warmup`, ``make setup``).

numba compiles a kernel on its first call and caches the machine code under ``__pycache__``;
doing it at install time keeps the first ``rfggd run`` from paying it. The kernels come in two
parts that share no top-level kernel, so that :mod:`rfggd_cli.warmup` compiles them in two
processes at once:

* ``"batch"``: :func:`~rfggd_cli.qp._kernels._solve_range` (every strictly convex problem,
  serial and threaded batches, n = 1 and n > 1, with and without equalities, the infeasible
  path with its certificate, the single-problem entry :mod:`rfggd_cli.qp.single`) and the
  backward kernel;
* ``"rest"``: the proximal-point kernel for PSD P (LPs) and the checks that verify Clarabel's
  answers (called from Python on single problems); :mod:`rfggd_cli.warmup` adds the
  scenarios' compiled rows.
"""

from __future__ import annotations

import time

import numpy as np

from rfggd_cli.qp import _kernels, _vjp, batch, single

PARTS = ("batch", "rest")


def _problems(n: int, p: int, m: int, B: int, scale: float) -> tuple[np.ndarray, ...]:
    """P = scale·I, q = 1, G = the first p rows of [I; −I], h = 1 (the first row −2 when the
    rows allow: one infeasible problem), A = 1, b = 0, as (B, ...) C arrays."""
    P = np.broadcast_to(scale * np.eye(n), (B, n, n)).copy()
    q = np.ones((B, n))
    G = np.broadcast_to(np.vstack([np.eye(n), -np.eye(n)])[:p], (B, p, n)).copy()
    h = np.ones((B, p))
    h[0, 0] = -2.0 if p > n else h[0, 0]
    return P, q, G, h, np.ones((B, m, n)), np.zeros((B, m))


SHAPES = ((1, 2, 0), (3, 4, 0), (3, 4, 1))  # (n, p, m)


def warm_up(part: str | None = None) -> float:
    """Call the kernels of ``part`` (None: both) on small problems of every path; returns the
    seconds it took."""
    start = time.perf_counter()
    if part in (None, "batch"):
        for n, p, m in SHAPES:
            for B in (1, 300):
                arrays = _problems(n, p, m, B, 1.0)
                z, lam, nu, act, *_ = _kernels.solve_batch(*arrays)
                P, q, G, _, A, _ = arrays
                _vjp.vjp_batch(P, G, A, *(np.nan_to_num(v) for v in (z, lam, nu)), act, q)
                if m == 0:  # the single-problem entry (qp/single.py)
                    single.solve_single(*(a[0] for a in arrays[:4]))
    if part in (None, "rest"):
        for n, p, m in SHAPES:
            P, q, G, h, A, b = _problems(n, p, m, 2, 0.0)  # an LP: the proximal-point path
            z, lam, nu = np.empty((2, n)), np.empty((2, p)), np.empty((2, m))
            act, codes = np.zeros((2, p), dtype=np.bool_), np.zeros((2, 2), dtype=np.int8)
            _kernels._solve_proximal(P, q, G, h, A, b, z, lam, nu, act, *codes,
                                     np.arange(2), 200, 1e-9)  # fmt: skip
        _clarabel_checks()
    return time.perf_counter() - start


def _clarabel_checks() -> None:
    """Clarabel's answers verified: optimal (polish, KKT), infeasible (Farkas), unbounded."""
    P = np.stack([np.eye(2), np.eye(2), np.zeros((2, 2))])
    q = np.array([[1.0, 1.0], [0.0, 0.0], [-1.0, 0.0]])
    G = np.stack(
        [np.eye(2), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([[0.0, 1.0], [0.0, -1.0]])]
    )
    h = np.array([[1.0, 1.0], [0.0, -1.0], [1.0, 1.0]])
    for m in (0, 1):
        batch.solve_batch(P, q, G, h, np.ones((3, m, 2)), np.zeros((3, m)), backend="clarabel")


__all__ = ["PARTS", "warm_up"]

"""``python -m rfggd_cli.qp.warmup``: compile and cache the numba kernels once (``make setup``).

numba compiles a kernel on its first call and caches the machine code under ``__pycache__``;
doing it at install time keeps the first ``rfggd run`` from paying ~15 s of compilation.
"""

from __future__ import annotations

import time

import numpy as np

from rfggd_cli.qp import _kernels


def warm_up() -> float:
    """Call every kernel on small problems of both paths (serial/parallel, n = 1 and n > 1)."""
    start = time.perf_counter()
    for n, p in ((1, 2), (3, 4)):
        for B in (1, 300):
            P = np.broadcast_to(np.eye(n), (B, n, n)).copy()
            q = np.ones((B, n))
            G = np.broadcast_to(np.eye(p, n), (B, p, n)).copy()
            h = np.ones((B, p))
            z, lam, act, _ = _kernels.solve_batch(P, q, G, h)
            _kernels.vjp_batch(P, G, z, lam, act, np.ones((B, n)))
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"numba kernels compiled and cached in {warm_up():.1f} s")

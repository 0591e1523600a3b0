"""``python -m rfggd_cli.warmup``: compile and cache every numba kernel once (``make setup``).

The QP layer's kernels (:func:`rfggd_cli.qp.warmup.warm_up`) in its two parts and the SOCP
layer's interior point kernel (:mod:`rfggd_cli.socp._ipm`, for conic controllers) as a third,
each in its own process at once (numba compiles in one thread; two cores share three parts),
the compiled rows of the scenarios that have them (the leader-follower, with and without bound
rows) beside the QP layer's second part, so that the first ``rfggd run`` after an install pays
no compilation. A kernel
another part needs too (a leaf of both) is compiled by both; numba writes each cache file whole
(a temporary file renamed), so the two agree.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from rfggd_cli.qp.warmup import PARTS
from rfggd_cli.qp.warmup import warm_up as warm_up_qp


def warm_up_scenario_kernels() -> None:
    """The leader-follower's compiled rows, with and without bound rows."""
    from rfggd_cli.scenarios import _leader_follower_kernel as leader_follower_kernel
    from rfggd_cli.scenarios.leader_follower import leader_follower_scenario

    for bounds in ({}, {"v": (-4.0, 4.0)}):
        sc = leader_follower_scenario(input_bounds=bounds)
        x, theta = np.tile(sc.x0, (2, 1)), np.tile(sc.theta0, (2, 1))
        leader_follower_kernel.step_data(sc.controller, 0.0, x, theta)


def warm_up_socp_kernels() -> None:
    """The SOCP interior point kernel: a batch of two problems of one row and one cone."""
    from rfggd_cli.socp import NormCone, socp_from_rows
    from rfggd_cli.socp.batch import solve_socp_batch

    cone = NormCone(np.eye(2), np.zeros(2), np.zeros(2), 1.0)
    prob = socp_from_rows(np.eye(2), np.ones(2), np.ones((1, 2)), np.ones(1), [cone])
    q, A, b = (np.stack([v, v]) for v in (prob.q, prob.A, prob.b))
    solve_socp_batch(prob.P, q, A, b, prob.dims)


ALL_PARTS = (*PARTS, "socp")


def warm_up_part(part: str) -> None:
    """One part: the SOCP kernel, or a part of the QP kernels (the scenario kernels with the
    second)."""
    if part == "socp":
        warm_up_socp_kernels()
        return
    warm_up_qp(part)
    if part == PARTS[-1]:
        warm_up_scenario_kernels()


def warm_up() -> float:
    """Compile every kernel, the parts in parallel processes; returns the seconds it took."""
    start = time.perf_counter()
    procs = [
        subprocess.Popen([sys.executable, "-m", "rfggd_cli.warmup", "--part", part])
        for part in ALL_PARTS
    ]
    failed = [part for part, proc in zip(ALL_PARTS, procs, strict=True) if proc.wait() != 0]
    if failed:
        raise SystemExit(f"the warm-up of {', '.join(failed)} failed (its error is above)")
    return time.perf_counter() - start


if __name__ == "__main__":
    if sys.argv[1:2] == ["--part"] and sys.argv[2:3] and sys.argv[2] in ALL_PARTS:
        warm_up_part(sys.argv[2])
    else:
        print(f"numba kernels compiled and cached in {warm_up():.1f} s")

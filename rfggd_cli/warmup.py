"""``python -m rfggd_cli.warmup``: compile and cache every numba kernel once (``make setup``).

The QP layer's kernels (:func:`rfggd_cli.qp.warmup.warm_up`: every specialisation it uses) and
the compiled rows of the scenarios that have them (the leader-follower, with and without bound
rows), so that the first ``rfggd run`` after an install pays no compilation.
"""

from __future__ import annotations

import time

import numpy as np

from rfggd_cli.qp.warmup import warm_up as warm_up_qp
from rfggd_cli.scenarios import _leader_follower_kernel as leader_follower_kernel
from rfggd_cli.scenarios.leader_follower import leader_follower_scenario


def warm_up_scenario_kernels() -> None:
    """The leader-follower's compiled rows, with and without bound rows."""
    for bounds in ({}, {"v": (-4.0, 4.0)}):
        sc = leader_follower_scenario(input_bounds=bounds)
        x, theta = np.tile(sc.x0, (2, 1)), np.tile(sc.theta0, (2, 1))
        leader_follower_kernel.step_data(sc.controller, 0.0, x, theta)


def warm_up() -> float:
    """Compile every kernel; returns the seconds it took."""
    start = time.perf_counter()
    warm_up_qp()
    warm_up_scenario_kernels()
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"numba kernels compiled and cached in {warm_up():.1f} s")

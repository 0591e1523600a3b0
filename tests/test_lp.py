"""The feasible-direction LP (re-parameterised Clarabel) against scipy's HiGHS."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from rfggd_cli.adapt.lp import DirectionLP, linearised_rows


def test_direction_lp_matches_highs_on_random_problems_with_one_solver_object():
    rng = np.random.default_rng(0)
    lp = DirectionLP(3, 40)
    for _ in range(25):
        k = int(rng.integers(0, 40))
        A = rng.normal(size=(k, 3))
        b = rng.uniform(0.0, 1.0, size=k)  # d = 0 is feasible, as in RFGGD
        c = rng.normal(size=3)
        lo, hi = -rng.uniform(0.1, 2, 3), rng.uniform(0.1, 2, 3)
        d = lp.solve(c, A, b, lo, hi)
        ref = linprog(
            -c,
            A_ub=A if k else None,
            b_ub=b if k else None,
            bounds=list(zip(lo, hi, strict=True)),
            method="highs",
        )
        assert ref.status == 0
        assert c @ d >= -ref.fun - 1e-6  # optimal value
        assert (A @ d <= b + 1e-7).all() and (d >= lo - 1e-12).all() and (d <= hi + 1e-12).all()


def test_linearised_rows_drop_rounding_level_gradients():
    margins = np.array([[0.0, 0.5], [0.0, 0.2]])
    d_margins = np.array([[[1e-17, 0.0], [0.3, -0.1]], [[0.0, 0.0], [0.2, 0.4]]])
    A, b = linearised_rows(margins, d_margins)
    np.testing.assert_array_equal(A, -np.array([[0.3, -0.1], [0.2, 0.4]]))
    np.testing.assert_array_equal(b, [0.5, 0.2])

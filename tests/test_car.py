"""The car scenario: reference values of the original code, the physical limit, heatmaps."""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import parse_config
from rfggd_cli.scenarios.car import car_scenario, max_feasible_steps
from rfggd_cli.sweep import run_sweep
from tests.car_recursion import car_time_to_infeasibility


@pytest.mark.parametrize(("a", "b", "x0", "expected"), [(3.0, 1.0, 0.5, 91), (0.2, 4.5, 0.1, 43)])
def test_reference_values_of_the_original_code(a, b, x0, expected):
    roll = rollout(car_scenario(x0=x0), np.array([a, b]), 150)
    assert roll.time_to_infeasibility[0] == expected
    assert roll.status[expected, 0] == 1  # infeasible, not a numerical failure
    assert (roll.status[:expected, 0] == 0).all()


def test_physical_limit_142():
    assert max_feasible_steps(0.3, 0.01) == 142
    roll = rollout(car_scenario(), np.array([100.0, 100.0]), 150)
    assert roll.time_to_infeasibility[0] == 142
    # no parameter in the safe box does better (coarse scan, closed form)
    g = np.linspace(0.0, 100.0, 41)
    A, B = np.meshgrid(g, g, indexing="ij")
    assert car_time_to_infeasibility(A, B).max() == 142


def test_lp_solution_is_max_u_on_the_upper_constraint():
    roll = rollout(car_scenario(), np.array([3.0, 1.0]), 150)
    x, t = roll.x[:91, 0, 0], roll.t[:91]
    np.testing.assert_allclose(roll.z[:91, 0, 0], 0.3 + 1.0 * (1 + 0.3 * t - x), atol=1e-12)
    np.testing.assert_allclose(roll.margins[:91, 0, 1], 0.0, atol=1e-12)


@pytest.mark.parametrize("c", [0.3, 0.7])
def test_heatmap_matches_closed_form_recursion_cell_by_cell(c):
    config = parse_config(
        {
            "scenario": "car",
            "dt": 0.01,
            "steps": 150,
            "car": {"x0": 0.5, "c": c},
            "sweep": {
                "axes": {
                    "a": {"start": 0.1, "stop": 5.0, "num": 12},
                    "b": {"start": 0.1, "stop": 5.0, "num": 9},
                },
                "chunk_size": 25,
            },
        }
    )
    res = run_sweep(config)
    a = np.array([float(v) for v in res.column("a")])
    b = np.array([float(v) for v in res.column("b")])
    tti = np.array([int(v) for v in res.column("time_to_infeasibility")])
    expected = car_time_to_infeasibility(a, b, c=c)
    np.testing.assert_array_equal(tti, expected)
    assert len(set(tti.tolist())) > 5  # a non-trivial map
    # grid order: a is the first axis, b varies fastest
    assert a[0] == a[8] and b[0] != b[1]
    feasible = [v == "true" for v in res.column("feasible")]
    assert feasible == (tti >= 150).tolist()

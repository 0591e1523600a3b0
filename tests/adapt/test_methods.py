"""Every adaptation method behind the one protocol: known optima, the budget, determinism per
seed, a method added in one file, failing candidates recorded, the compare command."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.adapt.assess import objective
from rfggd_cli.adapt.method import Problem, make_method, run_method
from rfggd_cli.adapt.registry import method_names
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.artifacts import read_csv
from rfggd_cli.cli import app
from rfggd_cli.scenarios.car import car_scenario
from tests.paths import CONFIGS

BLACK_BOX = ["grid", "random", "cmaes", "optuna"]
RFGGD = ["rfggd", "rfggd_paper", "rfggd_unconstrained", "rfggd_starts"]


def car_problem(budget: float, seed: int = 0, steps: int = 142, cost: float = 1.0) -> Problem:
    """The car over 142 steps: feasible throughout exactly where T reaches the physical limit
    (a = 100 with b large enough), so the optimum is known: objective 142 + 1.5."""
    return Problem(car_scenario(), steps, budget=budget, seed=seed, sensitivity_cost=cost)


def run(name: str, budget: float, seed: int = 0, **kw):
    problem = car_problem(budget, seed, **kw)
    return run_method(make_method(name, AdaptSettings(seed=seed)), problem)


def test_every_builtin_method_is_registered():
    assert set(method_names()) >= {"constant", *BLACK_BOX, *RFGGD}


@pytest.mark.parametrize("name", [*BLACK_BOX, "rfggd", "rfggd_starts"])
def test_each_method_finds_the_known_optimum_of_the_car(name):
    result = run(name, budget=200)
    assert result.first.T == 91  # θ₀ = (3, 1)
    assert result.result.T == 142
    assert objective(result.result, 142) == pytest.approx(142 + 1.5)
    a, b = result.result.theta
    from tests.car_recursion import car_time_to_infeasibility

    assert car_time_to_infeasibility(a, b, x0=0.5, steps=142) == 142  # independent closed form


def test_the_paper_variant_and_constant_do_not_reach_it():
    assert run("constant", 200).result.T == 91
    assert 91 < run("rfggd_paper", 200).result.T < 142


@pytest.mark.parametrize("name", ["constant", *BLACK_BOX, *RFGGD])
@pytest.mark.parametrize("budget", [5, 37])
def test_no_method_exceeds_its_budget(name, budget):
    problem = car_problem(budget, cost=2.5)
    run_method(make_method(name, AdaptSettings(starts=16 if name == "rfggd" else 0)), problem)
    assert problem.used <= budget
    assert problem.rollouts + 2.5 * problem.passes == problem.used
    assert [u for u, _ in problem.trace] == sorted(u for u, _ in problem.trace)
    assert all(u <= budget for u, _ in problem.trace)


@pytest.mark.parametrize("name", ["random", "cmaes", "optuna", "rfggd_starts"])
def test_seeded_methods_are_deterministic_per_seed(name):
    a, b, c = run(name, 60, seed=3), run(name, 60, seed=3), run(name, 60, seed=4)
    assert a.method.seeded
    ta = [h.theta.tolist() for h in a.method.history]
    assert ta == [h.theta.tolist() for h in b.method.history]
    assert ta != [h.theta.tolist() for h in c.method.history]
    np.testing.assert_array_equal(a.result.theta, b.result.theta)


def test_a_method_added_in_one_file_runs_everywhere(tmp_path):
    import tests.adapt.toy_method  # noqa: F401  (registers "coordinate")

    assert "coordinate" in method_names()
    result = run("coordinate", 40)
    assert result.result.T > 91 and result.problem.used <= 40
    out = tmp_path / "cmp"
    args = ["compare", str(CONFIGS / "car.yaml"), "--methods", "constant,coordinate"]
    res = CliRunner().invoke(app, [*args, "--budget", "20", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert set(read_csv(out / "compare.csv")["method"]) == {"constant", "coordinate"}


def test_a_candidate_that_raises_is_a_recorded_failure_not_a_crash():
    """The fragile scenario's barrier raises for a > 50 (a bug in a user's model): random search
    and Optuna over the box meet it, record it, and finish."""
    from tests.scenarios_for_tests import fragile_car

    for name in ("random", "optuna"):
        problem = Problem(fragile_car(), 142, budget=64, seed=1)
        result = run_method(make_method(name, AdaptSettings(seed=1)), problem)
        assert problem.failures > 0
        failed = [h for h in result.method.history if h.infeasibility == float("inf")]
        assert failed and all(h.time_to_infeasibility == 0 for h in failed)
        assert result.result.T > 0 and result.result.theta[0] <= 50


def test_the_scalarised_objective_keeps_large_rewards_apart():
    """Leader-follower reward sums are about 350: the scalarisation must still order them
    (a logistic rounds every sum above ~37 to the same number)."""
    from types import SimpleNamespace

    def feasible(reward):
        return SimpleNamespace(T=1000, infeasibility=0.0, reward=reward)

    values = [objective(feasible(r), 1000) for r in (-1e4, -351.0, -350.0, 0.0, 347.7, 347.8, 1e4)]
    assert all(a < b for a, b in itertools.pairwise(values))
    assert all(1001 < v < 1002 for v in values)
    worst_case2 = objective(SimpleNamespace(T=999, infeasibility=0.0, reward=1e9), 1000)
    assert worst_case2 < values[0]

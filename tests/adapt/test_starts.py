"""Global starts: deterministic Sobol points in the box (log-scaled rates), one batched rollout,
the best refined; and they find the feasible region the local method alone does not."""

from __future__ import annotations

import numpy as np

from rfggd_cli.adapt.rfggd import RFGGD
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.adapt.starts import RATE_FLOOR, rank_key, sobol_starts
from rfggd_cli.config import load_config
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

BOX = np.array([[0.0, 100.0], [0.0, 100.0], [-1.0, 1.0]])


def test_sobol_starts_are_seeded_log_scaled_for_rates_and_inside_the_box():
    a = sobol_starts(BOX, [True, True, False], 64, seed=7)
    b = sobol_starts(BOX, [True, True, False], 64, seed=7)
    c = sobol_starts(BOX, [True, True, False], 64, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (64, 3)
    assert (a >= BOX[:, 0]).all() and (a <= BOX[:, 1]).all()
    # rates: log-uniform on [RATE_FLOOR·hi, hi] -> about half of the points below the geometric
    # mean; the non-rate coordinate: uniform on [-1, 1] -> about half below 0
    geo = np.sqrt(RATE_FLOOR * 100.0 * 100.0)
    assert 24 <= (a[:, 0] < geo).sum() <= 40 and 24 <= (a[:, 2] < 0).sum() <= 40
    assert a[:, 0].min() >= RATE_FLOOR * 100.0


def test_rank_key_orders_like_the_acceptance_rule():
    keys = [rank_key(10, 0.5, 0.0), rank_key(10, 0.1, 0.0), rank_key(12, 9.0, 0.0),
            rank_key(20, 0.0, -1.0), rank_key(20, 0.0, 3.0)]  # fmt: skip
    assert sorted(range(5), key=keys.__getitem__) == [4, 3, 2, 1, 0]


def test_starts_get_the_bounded_leader_follower_out_where_the_local_method_stalls():
    overrides = [
        "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}", "adaptation.mode=offline",
        "steps=300", "adaptation.iterations=3",
    ]  # fmt: skip
    cfg = load_config(CONFIGS / "leader_follower.yaml", overrides)
    sc = build_scenario(cfg)
    local = RFGGD(sc, 300, AdaptSettings(iterations=3, trust_radius=0.05, trust_radius_max=1.0))
    stuck = local.run(sc.theta0)
    assert stuck.initial_time_to_infeasibility == 6 and stuck.final_time_to_infeasibility < 20
    settings = AdaptSettings(iterations=3, trust_radius=0.05, trust_radius_max=1.0, starts=16)
    first = RFGGD(sc, 300, settings).run(sc.theta0)
    again = RFGGD(sc, 300, settings).run(sc.theta0)
    assert first.final_time_to_infeasibility == 300
    assert first.start > 0 and len(first.start_thetas) == 16
    np.testing.assert_array_equal(first.theta, again.theta)  # seeded: the same run twice
    assert [c.time_to_infeasibility for c in first.history] == [
        c.time_to_infeasibility for c in again.history
    ]
    starts = [c for c in first.history if c.iteration == 0]
    assert len(starts) == 17 and sum(c.accepted for c in starts) == 3  # θ₀ + 16, best 3 refined
    assert first.rollouts >= 17  # the batched look at every start is counted


# -- starts under a budget (issue 26, item 17) ---------------------------------------------


def _car_run(name: str, budget: float, seed: int = 0):
    """``name`` on the car from θ₀ = (3, 1) over 142 steps, a sensitivity pass charged one
    rollout (the default charge of ``rfggd compare``)."""
    from rfggd_cli.adapt.method import Problem, make_method, run_method
    from rfggd_cli.scenarios.car import car_scenario

    problem = Problem(car_scenario(), 142, budget=budget, seed=seed, sensitivity_cost=1.0)
    return run_method(make_method(name, AdaptSettings(seed=seed)), problem)


def test_rfggd_starts_under_budget_30_reaches_what_rfggd_reaches_on_the_car(tmp_path):
    """``rfggd compare configs/car.yaml --methods random,rfggd,rfggd_starts --budget 30
    --seeds 1``: 64 starts used to take the whole budget and return θ₀ (91 steps)."""
    from typer.testing import CliRunner

    from rfggd_cli.artifacts import read_csv
    from rfggd_cli.cli import app

    out = tmp_path / "cmp"
    args = ["compare", str(CONFIGS / "car.yaml"), "--methods", "random,rfggd,rfggd_starts",
            "--budget", "30", "--seeds", "1", "--out", str(out), "-q"]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    rows = {r["method"]: r for r in _rows(read_csv(out / "compare.csv"))}
    assert rows["rfggd"]["time_to_infeasibility"] == "142"
    assert rows["rfggd_starts"]["time_to_infeasibility"] == "142"
    assert (rows["rfggd_starts"]["theta_a"], rows["rfggd_starts"]["theta_b"]) != ("3.0", "1.0")
    assert float(rows["rfggd_starts"]["budget_used"]) <= 30


def _rows(table: dict[str, list[str]]) -> list[dict[str, str]]:
    return [dict(zip(table, values, strict=True)) for values in zip(*table.values(), strict=True)]


def test_rfggd_starts_is_never_worse_than_rfggd_under_the_same_small_budget():
    """Under every budget the local run from θ₀ comes first, exactly as plain RFGGD's, so the
    starts can only add: never θ₀ where RFGGD improves on it, never a worse objective."""
    from rfggd_cli.adapt.assess import objective

    for budget in (4, 10, 20, 30, 64):
        plain = _car_run("rfggd", budget)
        assert plain.result.T > 91  # RFGGD improves on θ₀ = (3, 1) at each of these budgets
        for seed in (0, 1):
            starts = _car_run("rfggd_starts", budget, seed)
            assert starts.problem.used <= budget
            assert starts.result.T >= plain.result.T, (budget, seed)
            assert objective(starts.result, 142) >= objective(plain.result, 142), (budget, seed)
            assert not np.array_equal(starts.result.theta, [3.0, 1.0]), (budget, seed)


def test_under_a_budget_the_starts_take_at_most_their_share_of_what_the_local_run_left():
    from rfggd_cli.adapt.starts import STARTS_SHARE, starts_within

    assert starts_within(64, float("inf")) == 64
    assert [starts_within(64, b) for b in (1, 2, 30, 128, 1000)] == [0, 1, 15, 64, 64]
    plain = _car_run("rfggd", 30)  # the local run from θ₀ alone: 5 rollouts + 5 passes
    assert plain.problem.used == 10 and plain.result.T == 142
    run = _car_run("rfggd_starts", 30)
    local = [c for c in run.method.history if c.start == 0]
    starts = [c for c in run.method.history if c.start > 0 and c.iteration == 0]
    assert [c.theta.tolist() for c in local] == [c.theta.tolist() for c in plain.method.history]
    assert len(starts) == STARTS_SHARE * (30 - 10) == 10
    np.testing.assert_array_equal(run.result.theta, plain.result.theta)  # ties go to θ₀'s run
    unlimited = _car_run("rfggd_starts", float("inf"))
    assert len([c for c in unlimited.method.history if c.iteration == 0 and c.start > 0]) == 64


def test_a_sensitivity_pass_is_taken_only_when_a_candidate_can_follow():
    """Budget 2 with a pass charged one rollout: θ₀ (1) and a pass (1) would leave nothing for
    the step's candidate; RFGGD used to take both and evaluate the candidate anyway (3.0)."""
    run = _car_run("rfggd", 2)
    assert run.problem.used <= 2 and run.problem.passes == 0
    run = _car_run("rfggd", 3)
    assert run.problem.used == 3 and run.result.T == 131

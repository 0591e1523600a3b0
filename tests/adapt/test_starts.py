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

"""Online RFGGD with the shipped online settings: never fewer feasible steps than constant θ,
a predicted failure step that never moves earlier, and the reward update only every
``replan_every`` steps.

The argument (``rfggd_cli/online.py``): every accepted update is at least as good as keeping θ
on the look-ahead by the acceptance order, so k + T_k (T_k: the feasible steps of θ's look-ahead
seen at control step k) never decreases, and the closed loop ends no earlier than
min(H, the constant θ's failure step).
"""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.config import load_config
from rfggd_cli.errors import ConfigError
from rfggd_cli.experiment import run_constant
from rfggd_cli.online import run_online
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

BOUNDED = "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}"


def online_and_constant(name: str, *sets: str):
    """(config, constant θ's feasible steps, the online result) with ``mode: online``."""
    cfg = load_config(CONFIGS / name, ["adaptation.mode=online", *sets])
    scenario = build_scenario(cfg)
    constant = int(run_constant(cfg, scenario).roll.time_to_infeasibility[0])
    res = run_online(scenario, cfg.steps, cfg.adaptation.horizon, cfg.adapt_settings())
    return cfg, constant, res


def predicted_failure_steps(res) -> np.ndarray:
    """k + T_k over the control steps (T_k: the look-ahead's feasible steps seen at step k)."""
    return np.array([k + T for k, (T, _) in enumerate(res.lookahead)])


def check_never_worse(cfg, constant: int, res) -> int:
    online = int(res.roll.time_to_infeasibility[0])
    assert online >= constant, (cfg.scenario, online, constant)
    assert np.all(np.diff(predicted_failure_steps(res)) >= 0)
    return online


@pytest.mark.parametrize(
    "name, sets, constant, online",
    [
        ("acc.yaml", ["controller.params.alpha=5"], 303, 1000),
        ("double_integrator.yaml", ["controller.params.p1=10", "controller.params.p2=3"], 121, 500),
        ("car_system.yaml", [], 91, 142),
        ("double_integrator_disc.yaml", [], 120, 500),  # SOCP controllers: a norm bound,
        ("acc_robust.yaml", [], 298, 1000),  # a robust barrier
    ],
)
def test_the_shipped_online_settings_reach_what_constant_theta_cannot(name, sets, constant, online):
    cfg, T0, res = online_and_constant(name, *sets)
    assert (T0, check_never_worse(cfg, T0, res)) == (constant, online)


def test_the_reward_update_waits_for_its_step_and_an_infeasible_lookahead_does_not():
    cfg, _, res = online_and_constant(
        "double_integrator.yaml", "controller.params.p1=10", "controller.params.p2=3"
    )
    N, H = cfg.adaptation.replan_every, cfg.adaptation.horizon
    assert (N, H) == (50, 100)
    steps = len(res.lookahead)
    changed = [k for k in range(1, steps) if not np.array_equal(res.theta_path[k],
                                                                res.theta_path[k - 1])]  # fmt: skip
    feasible_ahead = [k for k in changed if res.lookahead[k][0] == H]
    assert changed and all(k % N == 0 for k in feasible_ahead)
    assert any(res.lookahead[k][0] < H for k in changed)  # Case 2 at once, off the grid of N
    assert any(k % N != 0 for k in changed)
    # sensitivities: one per Case-2 update and one per reward step with a feasible look-ahead
    assert res.sensitivity_passes < steps // 10


def test_replan_every_one_is_adaptation_at_every_step():
    cfg, _, every = online_and_constant("car_system.yaml", "adaptation.replan_every=1")
    _, _, default = online_and_constant("car_system.yaml")
    assert cfg.adaptation.replan_every == 1
    # the car has no reward: Case 2 only, which replan_every never delays
    assert np.array_equal(every.theta_path, default.theta_path, equal_nan=True)


@pytest.mark.parametrize("value", ["0", "-3", "2.5", "'often'"])
def test_replan_every_must_be_a_positive_whole_number(value):
    with pytest.raises(ConfigError, match=r"adaptation\.replan_every"):
        load_config(CONFIGS / "acc.yaml", [f"adaptation.replan_every={value}"])


SHIPPED = [
    ("acc.yaml", []),
    ("acc_filter.yaml", []),
    ("acc_robust.yaml", []),
    ("acc_uncertain.yaml", []),
    ("car.yaml", []),
    ("car_system.yaml", []),
    ("double_integrator.yaml", []),
    ("double_integrator_disc.yaml", []),
    ("leader_follower.yaml", []),
    ("leader_follower.yaml", [BOUNDED]),
    ("leader_follower_system.yaml", []),
    ("leader_follower_uncertain.yaml", []),
]


@pytest.mark.slow
@pytest.mark.parametrize("name, sets", SHIPPED)
def test_online_never_ends_before_constant_theta_on_a_shipped_config(name, sets):
    cfg, T0, res = online_and_constant(name, *sets)
    check_never_worse(cfg, T0, res)


def test_every_shipped_config_is_in_the_never_worse_check():
    assert {p.name for p in CONFIGS.glob("*.yaml")} == {name for name, _ in SHIPPED}


def test_the_online_adapter_takes_the_configs_online_settings():
    from rfggd_cli import Controller, OnlineAdapter
    from rfggd_cli.online_adapter import DEFAULT_HORIZON

    acc = CONFIGS / "acc.yaml"
    shipped = OnlineAdapter(Controller.from_config(acc))
    assert (shipped.horizon, shipped.settings.replan_every) == (150, 50)
    assert shipped.settings.max_updates_per_step == 10
    unset = OnlineAdapter(Controller.from_config(acc, overrides=["adaptation.horizon=0"]))
    assert unset.horizon == DEFAULT_HORIZON == 20
    mine = OnlineAdapter(Controller.from_config(acc), horizon=5, replan_every=3)
    assert (mine.horizon, mine.settings.replan_every) == (5, 3)

"""One step of a scenario before any long work (rfggd_cli.scenarios.check): every shipped
scenario passes, and each kind of mistake in a scenario's own code is one line naming the
method (issue 26, item 19). The user-module cases through the real ``rfggd`` executable are in
tests/test_external_scenario.py."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

from rfggd_cli.config import load_config, parse_config
from rfggd_cli.config.registry import is_builtin
from rfggd_cli.control.dynamics import SingleIntegrator
from rfggd_cli.errors import ConfigError
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.scenarios.car import car_scenario
from rfggd_cli.scenarios.check import check_config, check_scenario
from tests.paths import CONFIGS

SHIPPED = ["car.yaml", "car_system.yaml", "acc.yaml", "double_integrator.yaml",
           "leader_follower.yaml"]  # fmt: skip


@pytest.mark.parametrize("config", SHIPPED)
def test_every_shipped_scenario_passes_its_one_step(config):
    """No false alarm on rfggd's own scenarios (which the commands do not re-check)."""
    check_scenario(build_scenario(load_config(CONFIGS / config)))


def test_the_commands_check_a_scenario_that_is_not_rfggds_own():
    from tests.scenarios_for_tests import OBSTACLES

    assert is_builtin(load_config(CONFIGS / "car.yaml").spec)
    assert not is_builtin(OBSTACLES)
    scenario = check_config(parse_config({"scenario": "tests.scenarios_for_tests:OBSTACLES",
                                          "dt": 0.02, "steps": 10}))  # fmt: skip
    assert scenario.param_names == ("alpha1", "alpha2", "k")


@dataclass(frozen=True)
class FlatG(SingleIntegrator):
    """g of shape (B, n_x) instead of (B, n_x, n_u)."""

    def g(self, t, x):
        return 1.0 + 0.0 * x


@dataclass(frozen=True)
class NanDrift(SingleIntegrator):
    def f(self, t, x):
        return np.nan * x


@dataclass(frozen=True)
class RealOnlyDrift(SingleIntegrator):
    """Fine on real states, but np.floor does not take the complex step's numbers."""

    def f(self, t, x):
        return 0.0 * np.floor(x)


def with_dynamics(dynamics):
    car = car_scenario()
    return dataclasses.replace(car, controller=dataclasses.replace(car.controller,
                                                                   dynamics=dynamics))  # fmt: skip


@pytest.mark.parametrize(
    ("dynamics", "line"),
    [
        (FlatG(1), "scenario car: g() of the dynamics returned an array of shape (2, 1), "
                   "expected an array of shape (2, 1, 1)"),
        (NanDrift(1), "scenario car: f() of the dynamics returned a value that is not finite "
                      "(NaN or inf) at x0, t = t0"),
        (RealOnlyDrift(1), "scenario car: the sensitivities of one step (complex-step "
                           "derivatives of the model) failed: TypeError: ufunc 'floor' not "
                           "supported for the input types, and the inputs could not be safely "
                           "coerced to any supported types according to the casting rule "
                           "''safe''"),
    ],
)  # fmt: skip
def test_a_broken_model_is_one_line_naming_the_method(dynamics, line):
    with pytest.raises(ConfigError) as info:
        check_scenario(with_dynamics(dynamics))
    assert info.value.problems == [line]


def test_a_reward_of_the_wrong_shape_is_named():
    car = dataclasses.replace(car_scenario(), reward=lambda t, x, u: 0.0)
    with pytest.raises(ConfigError) as info:
        check_scenario(car, name="my_car")
    assert info.value.problems == [
        "scenario my_car: the reward r(t, x, u) returned an array of shape (), expected an "
        "array of shape (2,), one value per row of x (2 states)"
    ]

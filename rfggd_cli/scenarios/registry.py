"""Scenario registry: config -> :class:`~rfggd_cli.scenarios.base.Scenario`.

Config-level names, blocks and parameter defaults live in :mod:`rfggd_cli.config`
(``SCENARIO_SCHEMAS``); this module maps each registered name to the function that builds the
numerical scenario from a validated config. ``register_builder`` adds a scenario.
"""

from __future__ import annotations

from collections.abc import Callable

from rfggd_cli.config import ExperimentConfig
from rfggd_cli.errors import ConfigError
from rfggd_cli.scenarios.base import Scenario
from rfggd_cli.scenarios.car import car_scenario
from rfggd_cli.scenarios.leader_follower import leader_follower_scenario

Builder = Callable[[ExperimentConfig], Scenario]


def _car(config: ExperimentConfig) -> Scenario:
    block = config.scenario_block
    p = config.controller.params
    return car_scenario(x0=block.x0, c=block.c, dt=config.dt, a=p["a"], b=p["b"])


def _leader_follower(config: ExperimentConfig) -> Scenario:
    block = config.scenario_block
    return leader_follower_scenario(
        dt=config.dt,
        params=dict(config.controller.params),
        follower_start=tuple(block.follower_start),
        leader_start=tuple(block.leader_start),
        leader_speed_x=block.leader_speed_x,
        leader_amplitude_y=block.leader_amplitude_y,
        leader_frequency=block.leader_frequency,
        fov_deg=block.fov_deg,
        s_min=block.s_min,
        s_max=block.s_max,
        slack_weight=block.slack_weight,
        reward_rho=block.reward_rho,
        input_bounds=dict(block.input_bounds) if block.input_bounds else None,
    )


BUILDERS: dict[str, Builder] = {"car": _car, "leader_follower": _leader_follower}


def register_builder(name: str, builder: Builder) -> None:
    """Register the scenario builder of a config-level scenario ``name``."""
    BUILDERS[name] = builder


def build_scenario(config: ExperimentConfig) -> Scenario:
    """The numerical scenario of a validated config."""
    try:
        builder = BUILDERS[config.scenario]
    except KeyError:
        raise ConfigError(f"scenario: no builder registered for {config.scenario!r}") from None
    return builder(config)

"""Scenarios: one module each (the car, the leader-follower, expression-defined systems), found
by name through :mod:`rfggd_cli.config.registry` (``register_scenario`` registers one of your
own); :mod:`~rfggd_cli.scenarios.build` turns a config into its numerical
:class:`~rfggd_cli.control.scenario.Scenario`.

What a scenario module defines, and what a plugin imports to write one, is re-exported here:
``ScenarioSpec`` and ``Figure`` (:mod:`rfggd_cli.config.spec`), ``Scenario`` and
``rate_bounds`` (:mod:`rfggd_cli.control.scenario`).
"""

from __future__ import annotations

from rfggd_cli.config.spec import Figure as Figure
from rfggd_cli.config.spec import ScenarioSpec as ScenarioSpec
from rfggd_cli.config.spec import ScenarioWithConstants as ScenarioWithConstants
from rfggd_cli.control.scenario import Scenario as Scenario
from rfggd_cli.control.scenario import rate_bounds as rate_bounds
from rfggd_cli.scenarios.build import build_scenario as build_scenario
from rfggd_cli.scenarios.build import make_scenario as make_scenario

__all__ = [
    "Figure",
    "Scenario",
    "ScenarioSpec",
    "ScenarioWithConstants",
    "build_scenario",
    "make_scenario",
    "rate_bounds",
]

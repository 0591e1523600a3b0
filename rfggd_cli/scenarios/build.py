"""The numerical scenario of a config: the only module of the scenarios package that parses one.

:func:`build_scenario` calls the scenario module's ``build(config)`` (its
:class:`~rfggd_cli.config.spec.ScenarioSpec`), applies the controller's robustness margin and
its input norm bounds and, for a scenario with uncertain constants, attaches how its closed loop
takes other values of them (``Scenario.with_constants``, used by Monte Carlo samples).
:func:`make_scenario` builds one from Python keywords, validated exactly like a config file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from rfggd_cli.config.loading import parse_config
from rfggd_cli.config.models import ExperimentConfig
from rfggd_cli.config.registry import find_scenario, register_scenario
from rfggd_cli.config.spec import ScenarioSpec
from rfggd_cli.control.scenario import Scenario, with_margin, with_norm_bounds


def build_scenario(config: ExperimentConfig) -> Scenario:
    """The numerical scenario of a validated config (module docstring)."""
    spec, c = config.spec, config.controller
    scenario = with_margin(spec.build(config), c.margin, c.tune_margin, c.margin_max)
    if not spec.expression_bounds:  # an expression system compiles its norm bounds itself
        norms = tuple((tuple(nb.inputs), nb.max) for nb in c.input_norm_bounds or ())
        scenario = with_norm_bounds(scenario, norms)
    # a ScenarioWithConstants, or a plugin's spec that defines with_constants itself
    swap = getattr(spec, "with_constants", None)
    if callable(swap):
        scenario = replace(scenario, with_constants=swap)
    return scenario


def make_scenario(
    spec: ScenarioSpec,
    *,
    dt: float = 0.01,
    params: Mapping[str, float] | None = None,
    input_bounds: Mapping[str, Any] | None = None,
    **block: Any,
) -> Scenario:
    """A scenario from Python keywords, validated like a config: the Euler step ``dt`` (s),
    parameters, input bounds, and the fields of the scenario's block (defaults elsewhere).

    A spec that its name does not find (one defined in a script) is registered for this process.
    """
    if find_scenario(spec.name) is not spec:
        register_scenario(spec, replace=True)
    data = {
        "scenario": spec.name,
        "dt": dt,
        "steps": 1,
        spec.name: block,
        "controller": {"params": dict(params or {}), "input_bounds": dict(input_bounds or {})},
    }
    return build_scenario(parse_config(data))


__all__ = ["build_scenario", "make_scenario"]

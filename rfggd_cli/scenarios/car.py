r"""Car with a shrinking safe set (paper Example 2; constants in the scenario guide).

1-D single integrator ẋ = u between a rear vehicle at t (speed 1) and a front vehicle at 1 + c t:

    h₁ = x − t       (rear, rate a),      h₂ = 1 + c t − x   (front, rate b),
    π(t, x; a, b) = argmax u  s.t.  ḣ₁ ≥ −a h₁,  ḣ₂ ≥ −b h₂      (an LP),

i.e. 1 − a h₁ ≤ u ≤ c + b h₂. The LP is feasible iff a h₁ + b h₂ ≥ 1 − c. The gap h₁ + h₂ =
1 − (1 − c) t closes at t = 1/(1 − c); with a, b ≤ 1/Δt the longest feasible run for c = 0.3 and
Δt = 0.01 is 142 steps. Built from the generic pieces (dynamics, barriers, CBF-CLF-QP builder).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field, StrictFloat, field_validator

from rfggd_cli.config.base import ConfigModel
from rfggd_cli.config.models import ExperimentConfig
from rfggd_cli.config.spec import Figure, ScenarioWithConstants
from rfggd_cli.control.cbf_clf_qp import CBFCLFQP, bound_rows
from rfggd_cli.control.certificates import AffineBarrier
from rfggd_cli.control.dynamics import SingleIntegrator
from rfggd_cli.control.scenario import Scenario, rate_bounds
from rfggd_cli.scenarios.build import make_scenario

PARAMS = {"a": 3.0, "b": 1.0}  # class-K rates (1/s) of the rear and front barriers
FLOOR_TOL = 1e-9  # steps; keeps ⌊1/((1 − c)Δt)⌋ from losing a step to rounding


class CarConfig(ConfigModel):
    """Paper Example 2: rear vehicle at t, front vehicle at 1 + c t, our car starts at x0 (m)."""

    x0: Annotated[StrictFloat, Field(ge=-1e6, le=1e6)] = 0.5
    c: Annotated[StrictFloat, Field(ge=-1e6)] = 0.3

    @field_validator("c")
    @classmethod
    def _check_c(cls, value: float) -> float:
        if value >= 1:
            raise ValueError(
                f"must be < 1 (the front vehicle is slower than the rear one, "
                f"whose speed is 1), got {value:g}"
            )
        return value


def car_controller(c: float, bounds: Mapping[str, tuple[float, float]] | None = None) -> CBFCLFQP:
    """The car's CBF-LP for front-vehicle speed c (m/s), optionally with bounds on u."""
    rear = AffineBarrier(name="h1", param="a", w=(1.0,), c0=0.0, c1=-1.0)
    front = AffineBarrier(name="h2", param="b", w=(-1.0,), c0=1.0, c1=c)
    dynamics = SingleIntegrator(1)
    return CBFCLFQP(
        dynamics=dynamics,
        barriers=(rear, front),
        linear_cost=(-1.0,),
        bounds=bound_rows(dynamics.input_names, dict(bounds or {})),
        param_names=tuple(PARAMS),
    )


def max_feasible_steps(c: float, dt: float) -> int:
    """The longest feasible run over 0 ≤ a, b ≤ 1/Δt: ⌊1/((1 − c) Δt)⌋ steps (142 for c = 0.3).

    With a = b = 1/Δt the first step puts the car on the front boundary (h₂ = 0) and keeps it
    there, so h₁ equals the gap 1 − (1 − c) t_k; step k is feasible iff a h₁ ≥ 1 − c, i.e.
    k ≤ 1/((1 − c)Δt) − 1. Smaller rates only shrink the feasible set of the LP.
    """
    return int(np.floor(1.0 / ((1.0 - c) * dt) + FLOOR_TOL))


def build(config: ExperimentConfig) -> Scenario:
    """The car scenario of a validated config."""
    block: CarConfig = config.block
    c, dt = block.c, config.dt
    names = tuple(PARAMS)
    return Scenario(
        name="car",
        controller=car_controller(c, config.controller.input_bounds),
        dt=dt,
        x0=np.array([block.x0]),
        theta0=np.array([config.controller.params[n] for n in names], dtype=float),
        bounds=rate_bounds(names, dt),
        info={
            "c": c,
            "x0": block.x0,
            "gap_closes_at": 1.0 / (1.0 - c),
            "max_feasible_steps": max_feasible_steps(c, dt),
            "title": {"c": "c", "x0": "x₀"},
        },
        extras=lambda t, x: {"rear": t, "front": 1.0 + c * t},
    )


def _draw(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    # the declared seam (pyproject.toml): a scenario draws with its own plot module, above it
    from rfggd_cli.plots.car import redraw_car

    return redraw_car(run_dir, metrics)


class CarSpec(ScenarioWithConstants):
    """The car; its constant is the front vehicle's speed c (m/s)."""

    def constants(self, block: Any) -> dict[str, float]:
        return {"c": float(block.c)}

    def with_constants(self, scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
        if "c" not in values:
            return scenario
        rear, front = scenario.controller.barriers
        front = dataclasses.replace(front, c1=np.asarray(values["c"], dtype=float))
        ctrl = dataclasses.replace(scenario.controller, barriers=(rear, front))
        return dataclasses.replace(scenario, controller=ctrl)


SCENARIO = CarSpec(
    name="car",
    description="1-D car between a rear and a slower front vehicle (paper Ex. 2): max u s.t. "
    "two CBFs",
    block=CarConfig,
    build=build,
    params=PARAMS,
    rate_params=("a", "b"),
    inputs=("u",),
    states=("x",),
    figures=(Figure("trajectory.png", _draw),),
)


def car_scenario(**options: Any) -> Scenario:
    """The car scenario from keyword options: ``dt`` (s), ``params``, ``input_bounds`` and the
    block's fields (``x0``, ``c``); everything else at its default."""
    return make_scenario(SCENARIO, **options)

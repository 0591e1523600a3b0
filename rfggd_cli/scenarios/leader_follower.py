r"""Leader-follower (paper Example 1 and §VI-B; constants in the scenario guide).

State x = (x_F, y_F, ψ, x_L, y_L): a unicycle follower with input u = (v, ω) and a leader point
moving with the known velocity (1, 12 sin(4π t)) m/s (Euler-stepped with the follower). With
s = ‖p_L − p_F‖ and s_d = (s_min + s_max)/2:

    h₁ = (s_max² − s²)/(s_max² − s_min²)   (α₁, keep within range)
    h₂ = (s² − s_min²)/(s_max² − s_min²)   (α₂, keep a minimum distance)
    h₃ = (cos β − cos(φ/2))/(1 − cos(φ/2)) (α₃, keep the leader in the field of view φ)
    V  = (s − s_d)²                          (k, with slack δ of weight Q)

    π(t, x; θ) = argmin ‖u‖² + Q δ² s.t. the three CBF rows and the CLF row (and input bounds
    if configured),  r_t = −(1/ρ) log Σ_i exp(−ρ h_i)   (smooth minimum of the barriers).

The leader's known velocity enters the conditions as ∂h/∂t: with the leader position carried as
uncontrolled state coordinates (g = 0, f = v_L(t)), ∇_{p_L}h · v_L(t) is exactly the ∂h/∂t of the
time-varying barrier h(t, p_F) = h(p_F, p_L(t)), and the Euler step moves the leader after the
follower.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field, StrictFloat, field_validator, model_validator

from rfggd_cli.config.base import ConfigModel, NonNegFloat, PositiveFloat
from rfggd_cli.config.models import ExperimentConfig
from rfggd_cli.config.spec import Figure, ScenarioWithConstants
from rfggd_cli.control.cbf_clf_qp import CBFCLFQP, bound_rows
from rfggd_cli.control.certificates import (
    DistanceBarrier,
    DistanceLyapunov,
    FieldOfViewBarrier,
    SmoothMinReward,
)
from rfggd_cli.control.dynamics import UnicycleWithLeader
from rfggd_cli.control.scenario import Scenario, rate_bounds
from rfggd_cli.scenarios.build import make_scenario

PARAMS = {"k": 0.1, "alpha1": 0.15, "alpha2": 0.15, "alpha3": 0.15}  # rates, 1/s


class LeaderFollowerConfig(ConfigModel):
    """Paper Example 1: a unicycle follower keeps a leader in its field of view and range.

    Leader velocity is (leader_speed_x, leader_amplitude_y sin(2π leader_frequency t)) m/s.
    """

    follower_start: tuple[StrictFloat, StrictFloat, StrictFloat] = (0.0, 0.2, 0.0)
    leader_start: tuple[StrictFloat, StrictFloat] = (1.0, 0.0)
    leader_speed_x: StrictFloat = 1.0
    leader_amplitude_y: StrictFloat = 12.0
    leader_frequency: NonNegFloat = 2.0
    fov_deg: Annotated[StrictFloat, Field(gt=0, lt=360)] = 60.0
    s_min: NonNegFloat = 0.3
    s_max: PositiveFloat = 3.0
    slack_weight: PositiveFloat = 100.0
    reward_rho: PositiveFloat = 10.0
    input_bounds: Any = None  # moved to controller.input_bounds; refused with a pointer there

    @field_validator("input_bounds")
    @classmethod
    def _moved(cls, value: Any) -> None:
        if value is not None:
            raise ValueError(
                "moved to `controller.input_bounds` (the key every scenario uses), e.g. "
                "controller: {input_bounds: {v: [-4, 4], omega: [-4, 4]}}"
            )
        return None

    @model_validator(mode="after")
    def _check_range(self) -> LeaderFollowerConfig:
        if not self.s_min < self.s_max:
            raise ValueError(
                f"expected s_min < s_max, got s_min = {self.s_min:g}, s_max = {self.s_max:g}"
            )
        return self


def _compiled_rows() -> Any:
    """The compiled step data (numba: imported where a scenario is built, not to list it)."""
    from rfggd_cli.scenarios import _leader_follower_kernel as leader_follower_kernel

    return leader_follower_kernel.step_data


def build(config: ExperimentConfig) -> Scenario:
    """The leader-follower scenario of a validated config."""
    block: LeaderFollowerConfig = config.block
    s_min, s_max = block.s_min, block.s_max
    h1 = DistanceBarrier(name="h1", param="alpha1", kind="max", s_min=s_min, s_max=s_max)
    h2 = DistanceBarrier(name="h2", param="alpha2", kind="min", s_min=s_min, s_max=s_max)
    h3 = FieldOfViewBarrier(name="h3", param="alpha3", fov_deg=block.fov_deg)
    clf = DistanceLyapunov(name="V", param="k", s_d=0.5 * (s_min + s_max))
    dyn = UnicycleWithLeader(block.leader_speed_x, block.leader_amplitude_y, block.leader_frequency)
    ctrl = CBFCLFQP(
        dynamics=dyn,
        barriers=(h1, h2, h3),
        clfs=(clf,),
        cost_hessian=((2.0, 0.0), (0.0, 2.0)),  # cost ‖u‖² = v² + ω²
        slack_weights=(block.slack_weight,),
        bounds=bound_rows(dyn.input_names, dict(config.controller.input_bounds)),
        param_names=tuple(PARAMS),
        compiled=_compiled_rows(),
    )
    x0 = np.array([*block.follower_start, *block.leader_start], dtype=float)
    return Scenario(
        name="leader_follower",
        controller=ctrl,
        dt=config.dt,
        x0=x0,
        theta0=np.array([config.controller.params[n] for n in PARAMS], dtype=float),
        bounds=rate_bounds(tuple(PARAMS), config.dt),
        reward=SmoothMinReward(barriers=(h1, h2, h3), rho=block.reward_rho),
        info={"fov_deg": block.fov_deg, "s_min": s_min, "s_max": s_max, "s_d": clf.s_d},
    )


def _draw(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    # the declared seam (pyproject.toml): a scenario draws with its own plot module, above it
    from rfggd_cli.plots.leader_follower import redraw_leader_follower

    return redraw_leader_follower(run_dir, metrics)


LEADER_CONSTANTS = ("leader_speed_x", "leader_amplitude_y", "leader_frequency")


class LeaderFollowerSpec(ScenarioWithConstants):
    """The leader-follower; its constants are the leader's motion (m/s, m/s, Hz)."""

    def constants(self, block: Any) -> dict[str, float]:
        return {name: float(getattr(block, name)) for name in LEADER_CONSTANTS}

    def with_constants(self, scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
        changed = {n: np.asarray(v, dtype=float) for n, v in values.items()}
        dyn = dataclasses.replace(scenario.dynamics, **changed)
        ctrl = dataclasses.replace(scenario.controller, dynamics=dyn)
        return dataclasses.replace(scenario, controller=ctrl)


SCENARIO = LeaderFollowerSpec(
    name="leader_follower",
    description="unicycle follower keeping a leader in its field of view and range (paper Ex. 1)",
    block=LeaderFollowerConfig,
    build=build,
    params=PARAMS,
    rate_params=tuple(PARAMS),
    inputs=("v", "omega"),
    states=("x", "y", "psi", "leader_x", "leader_y"),
    figures=(Figure("leader_follower.png", _draw),),
    default_mode="online",
)


def leader_follower_scenario(**options: Any) -> Scenario:
    """The leader-follower scenario from keyword options: ``dt`` (s), ``params``,
    ``input_bounds`` and the block's fields; everything else at its default."""
    return make_scenario(SCENARIO, **options)

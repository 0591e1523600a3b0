"""A scenario: the controller π_QP(t, x; θ), its dynamics, the start state and an optional reward.

Everything numerical about a run is here; a scenario module's ``build(config)`` turns a validated
config into a :class:`Scenario` (:mod:`rfggd_cli.scenarios.build`). ``theta`` vectors are ordered
as ``param_names``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP, NormBoundRow
from rfggd_cli.control.dynamics import ControlAffine

Reward = Callable[[Any, Any, Any], Any]  # r(t, x (B, n_x), u (B, n_u)) -> (B,)
Extras = Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]  # (t (K,), x (K, n_x))
# (scenario, {constant: (K,) values}) -> the scenario whose dynamics and barriers use them
WithConstants = Callable[["Scenario", Mapping[str, Any]], "Scenario"]


@dataclass(frozen=True)
class Scenario:
    """A closed loop to roll out.

    controller: the CBF-CLF-QP builder; dt: Euler step (s); x0: start state (n_x,);
    theta0: parameters (n_θ,) in ``controller.param_names`` order; bounds: per parameter
    (lo, hi) box kept by adaptation (0 ≤ α ≤ 1/Δt for class-K rates); reward: r(t, x, u) or None;
    info: scenario constants for titles and metadata; extras: extra trajectory columns
    (e.g. the car's vehicle positions) from times and states; with_constants: the same closed
    loop with other values of the scenario's physical constants (the true systems of Monte
    Carlo samples, :mod:`rfggd_cli.samples`), None for a scenario without uncertain constants.
    """

    name: str
    controller: CBFCLFQP
    dt: float
    x0: np.ndarray
    theta0: np.ndarray
    bounds: np.ndarray  # (n_θ, 2)
    t0: float = 0.0
    reward: Reward | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    extras: Extras | None = None
    with_constants: WithConstants | None = field(default=None, compare=False, repr=False)

    @property
    def dynamics(self) -> ControlAffine:
        return self.controller.dynamics

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.controller.param_names

    def theta_from(self, params: Mapping[str, float]) -> np.ndarray:
        """θ vector from a name -> value mapping (missing names keep ``theta0``)."""
        th = self.theta0.copy()
        for i, n in enumerate(self.param_names):
            if n in params:
                th[i] = float(params[n])
        return th

    def params_dict(self, theta: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.param_names, theta, strict=True)}


def rate_bounds(names: tuple[str, ...], dt: float) -> np.ndarray:
    """Box 0 ≤ θ_i ≤ 1/Δt for class-K rates (the discrete condition keeps h's sign there)."""
    return np.array([[0.0, 1.0 / dt] for _ in names])


MARGIN_PARAM = "margin"


def with_margin(scenario: Scenario, margin: float, tune: bool, margin_max: float) -> Scenario:
    """The scenario with robustness margin ε = ``margin`` in every CBF row
    (:mod:`rfggd_cli.control.cbf_clf_qp`); with ``tune``, ε becomes the last parameter,
    ``margin``, in the box 0 ≤ ε ≤ ``margin_max``, starting at ``margin``."""
    if not tune and not margin:
        return scenario
    ctrl = scenario.controller
    if not tune:
        return replace(scenario, controller=replace(ctrl, margin=float(margin)))
    ctrl = replace(ctrl, param_names=(*ctrl.param_names, MARGIN_PARAM), margin_param=MARGIN_PARAM)
    return replace(
        scenario,
        controller=ctrl,
        theta0=np.append(scenario.theta0, float(margin)),
        bounds=np.vstack([scenario.bounds, [[0.0, float(margin_max)]]]),
    )


def with_norm_bounds(
    scenario: Scenario, norm_bounds: tuple[tuple[tuple[str, ...], float], ...]
) -> Scenario:
    """The scenario whose controller also bounds ‖u_I‖₂ ≤ c for each (inputs I by name, c):
    second-order cones, so that its controller is an SOCP (:mod:`rfggd_cli.control.cbf_clf_qp`)."""
    if not norm_bounds:
        return scenario
    names = scenario.dynamics.input_names
    rows = tuple(
        NormBoundRow(tuple(names.index(n) for n in inputs), tuple(inputs), float(value))
        for inputs, value in norm_bounds
    )
    ctrl = scenario.controller
    return replace(scenario, controller=replace(ctrl, norm_bounds=ctrl.norm_bounds + rows))


__all__ = ["MARGIN_PARAM", "Extras", "Reward", "Scenario", "WithConstants", "rate_bounds",
           "with_margin", "with_norm_bounds"]  # fmt: skip

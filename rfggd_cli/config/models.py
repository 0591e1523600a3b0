"""Pydantic models of an experiment config: sweep grid, controller, adaptation, the experiment.

A config names a scenario (``scenario: car``), the Euler step ``dt`` (s) and the rollout length
``steps``, the scenario's own block under the key named after it (validated against the
scenario's registered block model, :mod:`rfggd_cli.scenarios`), the controller's parameters θ
under ``controller.params``, input bounds under ``controller.input_bounds``, the adaptation
settings and an optional sweep grid.

Parameters the scenario declares as class-K rates α (1/s) are kept in **0 ≤ α ≤ 1/Δt**: with
explicit Euler steps the discrete CBF condition is h(t+1) ≥ (1 − α Δt) h(t), which keeps the
sign of h only there. The range is enforced for the configured values and for every sweep axis
over a rate (at the axis' extreme points).

Validation reports every problem as a ``dotted.key.path: message`` line of a
:class:`~rfggd_cli.errors.ConfigError`: all field errors at once (of the experiment and of the
scenario block), then, once the fields are valid, all cross-field errors at once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    PrivateAttr,
    StrictFloat,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from rfggd_cli.config.base import (
    BoundValue,
    ConfigModel,
    NonNegFloat,
    NonNegInt,
    PositiveFloat,
    PositiveInt,
)
from rfggd_cli.config.messages import suggest, validation_problems
from rfggd_cli.errors import ConfigError

MAX_STEPS = 10_000_000
MIN_DT = 1e-9  # s; 1/dt bounds the class-K rates
RATE_TOL = 1e-9  # relative slack on α·dt ≤ 1, so that α = 1/dt from a linspace passes


# --------------------------------------------------------------------------------------------
# Sweep
# --------------------------------------------------------------------------------------------


class AxisSpec(ConfigModel):
    """One sweep axis: ``start``, ``stop``, ``num`` (inclusive, linear or log) or ``values``."""

    start: StrictFloat | None = None
    stop: StrictFloat | None = None
    num: PositiveInt | None = None
    scale: Literal["linear", "log"] = "linear"
    values: Annotated[list[StrictFloat], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _check_form(self) -> AxisSpec:
        ranged = [name for name in ("start", "stop", "num") if getattr(self, name) is not None]
        if self.values is not None:
            if ranged:
                given = ", ".join(f"`{name}`" for name in ranged)
                raise ValueError(
                    f"give either `values` or `start`, `stop`, `num`, got both `values` and {given}"
                )
            if self.scale != "linear":
                raise ValueError("`scale` applies to `start`, `stop`, `num`, not to `values`")
            return self
        missing = [f"`{name}`" for name in ("start", "stop", "num") if name not in ranged]
        if missing:
            raise ValueError(
                f"missing {', '.join(missing)} (give `start`, `stop` and `num`, or `values`)"
            )
        assert self.start is not None and self.stop is not None
        if self.scale == "log" and (self.start <= 0 or self.stop <= 0):
            raise ValueError(
                f"scale: log needs start > 0 and stop > 0, got start = "
                f"{self.start:g}, stop = {self.stop:g}"
            )
        if not math.isfinite(self.stop - self.start):
            raise ValueError("the span stop - start is too large to be represented")
        return self

    def size(self) -> int:
        """Number of points on the axis (without computing them)."""
        return len(self.values) if self.values is not None else int(self.num or 0)

    def points(self) -> list[float]:
        """The axis points: ``values``, or ``num`` points from ``start`` to ``stop`` inclusive,
        evenly spaced (``numpy.linspace``) or geometrically spaced (``numpy.geomspace``)."""
        import numpy as np

        if self.values is not None:
            return [float(v) for v in self.values]
        spacing = np.geomspace if self.scale == "log" else np.linspace
        with np.errstate(all="ignore"):
            return [float(v) for v in spacing(self.start, self.stop, self.num)]


_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ucx|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):\d{1,5}$"
)


def is_scheduler_address(text: str) -> bool:
    """``tcp://host:8786``-like (scheme optional; tcp, tls, ucx, ws, wss)."""
    return bool(_ADDRESS.match(text))


class SweepConfig(ConfigModel):
    """A parameter grid: axes in config order, the last axis varying fastest."""

    axes: Annotated[dict[str, AxisSpec], Field(min_length=1)]
    scheduler: str | None = None
    workers: PositiveInt | None = None
    chunk_size: PositiveInt = 2500
    max_cells: PositiveInt = 1_000_000

    @field_validator("scheduler")
    @classmethod
    def _check_scheduler(cls, value: str | None) -> str | None:
        if value is not None and not is_scheduler_address(value):
            raise ValueError(
                f"expected a Dask scheduler address like tcp://host:8786, got {value!r}"
            )
        return value

    @model_validator(mode="after")
    def _check_grid(self) -> SweepConfig:
        if self.scheduler is not None and self.workers is not None:
            raise ValueError(
                "give `scheduler` (an existing Dask cluster) or `workers` (a local "
                "cluster of that many processes), not both"
            )
        n_cells = self.n_cells()
        if n_cells > self.max_cells:
            shape = " x ".join(str(n) for n in self.grid_shape())
            raise ValueError(
                f"the grid has {n_cells:,} cells ({shape}), more than sweep.max_cells = "
                f"{self.max_cells:,}; raise `sweep.max_cells` (e.g. --set "
                f"sweep.max_cells={n_cells}) to run it"
            )
        return self

    def grid_shape(self) -> tuple[int, ...]:
        """Number of points per axis, in axis order."""
        return tuple(axis.size() for axis in self.axes.values())

    def n_cells(self) -> int:
        """Number of grid cells (product of the axis sizes)."""
        return math.prod(self.grid_shape())


# --------------------------------------------------------------------------------------------
# Controller, adaptation
# --------------------------------------------------------------------------------------------


class ControllerConfig(ConfigModel):
    """Controller parameters θ by name (class-K rates in 1/s, and ``k`` for a CLF), input bounds
    ``{input: [lo, hi]}`` (numbers, ``±.inf`` for an open side, or for expression systems
    expressions in t, x and the constants), the QP backend, and an optional robustness margin
    ε ≥ 0 in every CBF row (ḣ ≥ −α κ(h) + ε; with ``tune_margin`` it is a parameter, ``margin``,
    that adaptation tunes in 0 ≤ ε ≤ ``margin_max``)."""

    params: dict[str, NonNegFloat] = Field(default_factory=dict)
    input_bounds: dict[str, tuple[BoundValue, BoundValue]] = Field(default_factory=dict)
    backend: Literal["fast", "clarabel"] = "fast"
    margin: NonNegFloat = 0.0
    tune_margin: bool = False
    margin_max: PositiveFloat = 1.0

    @field_validator("input_bounds")
    @classmethod
    def _check_bounds(cls, value: dict[str, tuple[Any, Any]]) -> dict[str, tuple[Any, Any]]:
        for name, pair in value.items():
            numbers = [v for v in pair if not isinstance(v, str)]
            if len(numbers) == 2 and not numbers[0] < numbers[1]:
                raise ValueError(
                    f"{name}: expected [lo, hi] with lo < hi, got [{numbers[0]:g}, {numbers[1]:g}]"
                )
        return value


MODES = ("offline", "online")


class AdaptationConfig(ConfigModel):
    """How θ is adapted.

    ``mode: offline`` iterates RFGGD (at most ``iterations`` iterations) on the whole horizon
    from x₀, then runs the closed loop with the final θ; ``starts: N`` first draws N parameter
    vectors (scrambled Sobol, log-scaled for rates) and refines the best ``refine`` of them.
    ``mode: online`` adapts before every control step on a look-ahead of ``horizon`` steps
    (H = 0: constant θ), with up to ``max_updates_per_step`` Case-2 updates while the look-ahead
    is infeasible; ``horizon`` is ignored offline, ``iterations`` online. Without ``mode`` the
    scenario's default applies (``rfggd scenarios`` lists it; ``rfggd validate`` shows it).
    ``method`` names a registered method (``rfggd`` and its variants ``rfggd_paper``,
    ``rfggd_unconstrained``; the black-box baselines ``grid``, ``random``, ``cmaes``,
    ``optuna``; ``constant`` or ``none``); ``budget`` caps an offline method's cost in rollouts
    (default: unlimited for RFGGD, whose ``iterations`` end it, ``DEFAULT_BUDGET`` for the
    others). Online adaptation is RFGGD's. Trust-region radii are in parameter units (1/s).
    """

    method: str = "none"
    mode: Literal["offline", "online"] | None = None
    variant: Literal["verified", "paper", "unconstrained"] = "verified"
    iterations: NonNegInt = 20
    horizon: NonNegInt = 0
    starts: NonNegInt = 0
    refine: PositiveInt = 3
    max_updates_per_step: PositiveInt = 1
    budget: PositiveInt | None = None
    robust: RobustConfig | None = None

    @field_validator("method")
    @classmethod
    def _check_method(cls, value: str) -> str:
        from rfggd_cli.adapt.registry import ALIASES, method_names

        known = [*method_names(), *ALIASES]
        if value not in known:
            raise ValueError(
                f"expected one of {', '.join(known)}, got {value!r}{suggest(value, known)}"
            )
        return value

    def uses_rfggd(self) -> bool:
        """Whether the method is RFGGD (one of its variants)."""
        from rfggd_cli.adapt.registry import RFGGD_METHODS

        return self.method in RFGGD_METHODS

    trust_radius: PositiveFloat = 5.0
    trust_radius_min: PositiveFloat = 1e-3
    trust_radius_max: PositiveFloat = 100.0
    grow: Annotated[StrictFloat, Field(gt=1)] = 2.0
    shrink: Annotated[StrictFloat, Field(gt=0, lt=1)] = 0.5
    learning_rate: PositiveFloat = 0.01
    paper_box: PositiveFloat = 100.0

    @model_validator(mode="after")
    def _check_radii(self) -> AdaptationConfig:
        if not self.trust_radius_min <= self.trust_radius <= self.trust_radius_max:
            raise ValueError(
                "expected trust_radius_min <= trust_radius <= trust_radius_max, got "
                f"{self.trust_radius_min:g}, {self.trust_radius:g}, {self.trust_radius_max:g}"
            )
        return self


# --------------------------------------------------------------------------------------------
# Uncertainty
# --------------------------------------------------------------------------------------------


def _ordered(pair: tuple[float, float]) -> tuple[float, float]:
    lo, hi = pair
    if not lo <= hi:
        raise ValueError(f"expected [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
    return pair


Range = Annotated[tuple[StrictFloat | StrictInt, StrictFloat | StrictInt], AfterValidator(_ordered)]


class UncertaintyConfig(ConfigModel):
    """The true system differs from the model: per Monte Carlo sample, ``mismatch`` constants
    drawn uniformly in [lo, hi], additive Gaussian noise of standard deviation σ on ẋ of the
    ``disturbance`` states at every step, and the initial state drawn uniformly in the ``x0``
    ranges (absolute values); ``samples`` samples, seeded by ``seed``; batched ``chunk_size``
    samples at a time (chunks also run on Dask: with --workers/--scheduler, and on a local
    cluster started by itself for large evaluations unless ``auto_workers`` is false)."""

    mismatch: dict[str, Range] = Field(default_factory=dict)
    disturbance: dict[str, NonNegFloat] = Field(default_factory=dict)
    x0: dict[str, Range] = Field(default_factory=dict)
    samples: PositiveInt = 1000
    seed: NonNegInt = 0
    chunk_size: PositiveInt = 250
    auto_workers: bool = True


class RobustConfig(ConfigModel):
    """Robust RFGGD: adapt θ on ``samples`` sampled systems at once, ascending the ``worst``
    sample or the ``q``-quantile (``objective: quantile``); steps and starts are verified on
    ``verify`` fresh samples (a batched rollout, no sensitivities: cheap); ``starts`` Sobol
    points are ranked on the samples before the local iterations (default: ``adaptation.starts``).
    """

    samples: PositiveInt = 16
    objective: Literal["worst", "quantile"] = "worst"
    q: Annotated[StrictFloat, Field(gt=0, lt=1)] = 0.1
    iterations: NonNegInt = 10
    verify: PositiveInt = 64
    starts: NonNegInt | None = None


# --------------------------------------------------------------------------------------------
# The experiment
# --------------------------------------------------------------------------------------------


class ExperimentConfig(ConfigModel):
    """A whole experiment (module docstring). The scenario block is validated against the
    scenario's own model and available as :attr:`block`; missing parameters are filled with
    the scenario's defaults. Raises ConfigError (one line per problem) when invalid."""

    scenario: str
    dt: PositiveFloat  # s
    steps: Annotated[StrictInt, Field(ge=1, le=MAX_STEPS)]
    seed: Annotated[StrictInt, Field(ge=0, le=2**32 - 1)] = 0
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    adaptation: AdaptationConfig = Field(default_factory=AdaptationConfig)
    sweep: SweepConfig | None = None
    uncertainty: UncertaintyConfig | None = None
    _block: Any = PrivateAttr(default=None)

    @field_validator("dt")
    @classmethod
    def _check_dt(cls, value: float) -> float:
        if 0 < value < MIN_DT:
            raise ValueError(
                f"must be at least {MIN_DT:g} s (1/dt bounds the class-K rates), got {value:g}"
            )
        return value

    @model_validator(mode="wrap")
    @classmethod
    def _validate(cls, data: Any, handler: Any) -> ExperimentConfig:
        if not isinstance(data, Mapping):
            return handler(data)
        data = dict(data)
        problems, spec, block_data = _split_blocks(data, set(cls.model_fields))
        block = None
        if spec is not None:
            try:
                block = spec.block.model_validate({} if block_data is None else block_data)
            except ValidationError as exc:
                problems += validation_problems(exc, root=spec.block, prefix=spec.name)
        try:
            model = handler(data)
        except ValidationError as exc:
            names = _param_name_problems(spec, block, data.get("controller"))
            found = validation_problems(exc) + problems
            raise ConfigError(found + [p for p in names if p not in found]) from None
        if problems:
            raise ConfigError(problems)
        model._block = block
        problems = _resolve(model)
        if not problems and model.sweep is not None:
            from rfggd_cli.config.axes import sweep_problems

            problems = sweep_problems(model)
        if problems:
            raise ConfigError(problems)
        return model

    @property
    def spec(self) -> Any:
        """The registered :class:`~rfggd_cli.scenarios.spec.ScenarioSpec` of ``scenario``."""
        from rfggd_cli.scenarios.registry import find_scenario

        return find_scenario(self.scenario)

    @property
    def block(self) -> BaseModel:
        """The scenario's block (defaults filled)."""
        return self._block

    def param_names(self) -> list[str]:
        """The controller parameter names of the scenario, in θ order."""
        return list(self.controller.params)


def _split_blocks(data: dict[str, Any], fields: set[str]) -> tuple[list[str], Any, Any]:
    """Take the scenario block out of ``data`` (in place); problems with the scenario name and
    with blocks of other scenarios; returns (problems, spec or None, the raw block or None).

    Keys that are neither fields nor scenario blocks stay in ``data`` (pydantic reports them as
    unknown keys).
    """
    from rfggd_cli.scenarios.registry import find_scenario, scenario_names

    scenario = data.get("scenario")
    problems: list[str] = []
    spec = None
    if isinstance(scenario, str):
        try:
            spec = find_scenario(scenario)
        except ConfigError as exc:
            problems += exc.problems
        else:
            if spec is None:
                known = scenario_names()
                problems.append(
                    f"scenario: unknown scenario {scenario!r}{suggest(scenario, known)}; "
                    f"known scenarios: {', '.join(known)}"
                )
    block_data = None
    names = None
    for key in [k for k in data if isinstance(k, str) and k not in fields]:
        if spec is not None and key == spec.name:
            block_data = data.pop(key)
            continue
        names = scenario_names() if names is None else names
        if key in names and data.pop(key) is not None:
            problems.append(f"{key}: block for scenario `{key}`, but scenario is `{scenario}`")
    return problems, spec, block_data


def _unknown_params(spec: Any, block: Any, names: Any) -> list[str]:
    """Problems with parameter names the scenario does not have."""
    defaults = spec.parameters(block)
    expected = ", ".join(defaults) or "none"
    return [
        f"controller.params.{name}: not a parameter of scenario {spec.name} "
        f"(expected {expected}){suggest(name, defaults)}"
        for name in names
        if name not in defaults
    ]


def _param_name_problems(spec: Any, block: Any, controller: Any) -> list[str]:
    """The parameter-name checks on raw data, for when field validation already failed."""
    params = controller.get("params") if isinstance(controller, Mapping) else None
    if spec is None or not isinstance(params, Mapping):
        return []
    if block is None:  # the block is invalid: its defaults still name the parameters
        try:
            block = spec.block()
        except ValidationError:
            return []
    return _unknown_params(spec, block, [k for k in params if isinstance(k, str)])


def _resolve(config: ExperimentConfig) -> list[str]:
    """Check the parameters and input bounds against the scenario; fill default parameters."""
    spec, block = config.spec, config.block
    defaults = spec.parameters(block)
    problems = _unknown_params(spec, block, config.controller.params)
    given = config.controller.params
    for name, default in defaults.items():
        if name not in given and default is None:
            problems.append(f"controller.params.{name}: required by scenario {spec.name}")
    inputs = spec.input_names(block)
    for name in config.controller.input_bounds:
        if name not in inputs:
            problems.append(
                f"controller.input_bounds.{name}: not an input of scenario {spec.name} "
                f"(expected {', '.join(inputs) or 'none'}){suggest(name, inputs)}"
            )
        elif not spec.expression_bounds and any(
            isinstance(v, str) for v in config.controller.input_bounds[name]
        ):
            problems.append(
                f"controller.input_bounds.{name}: expected numbers or ±.inf (expressions in t "
                f"and x are for expression systems, `scenario: system`)"
            )
    if problems:
        return problems
    config.controller.params = {
        name: float(given.get(name, default)) for name, default in defaults.items()
    }
    if config.adaptation.mode is None:
        config.adaptation.mode = spec.default_mode
    a = config.adaptation
    from rfggd_cli.adapt.registry import VARIANT_OF

    if a.method in VARIANT_OF and a.variant not in ("verified", VARIANT_OF[a.method]):
        return [
            f"adaptation.variant: {a.variant} contradicts method {a.method} (which is "
            f"variant {VARIANT_OF[a.method]}); give one of them"
        ]
    if a.mode == "online" and a.method not in ("none", "constant") and not a.uses_rfggd():
        return [
            f"adaptation.method: {a.method} runs offline only (online adaptation is RFGGD's); "
            "set adaptation.mode: offline"
        ]
    problems = rate_problems(config.controller.params, spec.rates(block), config.dt)
    return problems + _uncertainty_problems(config) + spec.problems(config)


def _uncertainty_problems(config: ExperimentConfig) -> list[str]:
    """Names in the uncertainty block the scenario does not have; robust adaptation needs one."""
    u, spec, block = config.uncertainty, config.spec, config.block
    if u is None:
        if config.adaptation.robust is not None:
            return ["adaptation.robust: needs an uncertainty block (the systems to be robust to)"]
        return []
    constants, states = spec.constants(block), spec.state_names(block)
    out = [
        f"uncertainty.mismatch.{name}: not a constant of scenario {spec.name} (its constants: "
        f"{', '.join(constants) or 'none'}){suggest(name, constants)}"
        for name in u.mismatch
        if name not in constants
    ]
    for group, names in (("disturbance", u.disturbance), ("x0", u.x0)):
        out += [
            f"uncertainty.{group}.{name}: not a state of scenario {spec.name} (its states: "
            f"{', '.join(states)}){suggest(name, states)}"
            for name in names
            if name not in states
        ]
    return out


def rate_problems(params: Mapping[str, float], rates: Any, dt: float) -> list[str]:
    """Class-K rates outside 0 <= p <= 1/dt (p >= 0 is also checked by the field type)."""
    problems = []
    for name in rates:
        value = params[name]
        if value * dt > 1 + RATE_TOL:
            problems.append(
                f"controller.params.{name}: {name}·dt = {value * dt:.6g} exceeds 1 (the class-K "
                f"safe range is 0 <= {name} <= 1/dt = {1 / dt:.6g})"
            )
    return problems


__all__ = [
    "MAX_STEPS",
    "AdaptationConfig",
    "AxisSpec",
    "ControllerConfig",
    "ExperimentConfig",
    "SweepConfig",
    "rate_problems",
]

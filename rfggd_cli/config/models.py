"""The experiment config: scenario, Euler step, horizon, controller, and the blocks of the others.

A config names a scenario (``scenario: car``), the Euler step ``dt`` (s) and the rollout length
``steps``, the scenario's own block under the key named after it (validated against the
scenario's registered block model, :mod:`rfggd_cli.config.registry`), the controller's
parameters θ under ``controller.params``, input bounds under ``controller.input_bounds``, the
adaptation settings (:mod:`~rfggd_cli.config.adaptation`), an optional sweep grid
(:mod:`~rfggd_cli.config.sweep`), an optional uncertainty block
(:mod:`~rfggd_cli.config.uncertainty`) and the values of run-time signals in a run
(:mod:`~rfggd_cli.config.signals`).

The sweep block matters only to what sweeps it: a config validated without it (``parse_config``
with ``check_sweep=False``) is given it afterwards by :func:`attach_sweep`, which sets an
unusable block aside with the problems a whole config's validation would report for it
(:attr:`ExperimentConfig.sweep_problems`), so that a run needs no usable sweep block.

Parameters the scenario declares as class-K rates α (1/s) are kept in **0 ≤ α ≤ 1/Δt**: with
explicit Euler steps the discrete CBF condition is h(t+1) ≥ (1 − α Δt) h(t), which keeps the
sign of h only there. The range is enforced for the configured values and for every sweep axis
over a rate (at the axis' extreme points).

Validation reports every problem as a ``dotted.key.path: message`` line of a
:class:`~rfggd_cli.errors.ConfigError`: all field errors at once (of the experiment and of the
scenario block), then, once the fields are valid, all cross-field errors at once.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from rfggd_cli.adapt.registry import entry
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.config.adaptation import AdaptationConfig
from rfggd_cli.config.axes import sweep_problems
from rfggd_cli.config.base import (
    BoundValue,
    ConfigModel,
    Expression,
    NonNegFloat,
    PositiveFloat,
)
from rfggd_cli.config.figures import FiguresConfig
from rfggd_cli.config.limits import count_problems, workers_problem
from rfggd_cli.config.messages import validation_problems
from rfggd_cli.config.registry import find_scenario, scenario_names
from rfggd_cli.config.signals import signal_problems
from rfggd_cli.config.spec import ScenarioSpec
from rfggd_cli.config.sweep import SweepConfig
from rfggd_cli.config.uncertainty import UncertaintyConfig
from rfggd_cli.errors import ConfigError, suggest

MAX_STEPS = 10_000_000
MIN_DT = 1e-9  # s; 1/dt bounds the class-K rates
RATE_TOL = 1e-9  # relative slack on α·dt ≤ 1, so that α = 1/dt from a linspace passes


class NormBoundConfig(ConfigModel):
    """‖(u_i for i in ``inputs``)‖₂ ≤ ``max``: a second-order cone in the controller (``max`` a
    number, or for expression systems an expression in t, x and the constants)."""

    inputs: Annotated[list[str], Field(min_length=1)]
    max: Expression  # a number > 0, or for expression systems an expression in t, x

    @field_validator("max")
    @classmethod
    def _positive(cls, value: Any) -> Any:
        if not isinstance(value, str) and not value > 0:
            raise ValueError(f"expected a number > 0 or an expression, got {value:g}")
        return value

    @field_validator("inputs")
    @classmethod
    def _distinct(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value):
            raise ValueError(f"expected distinct inputs, got {value}")
        return value


class ControllerConfig(ConfigModel):
    """Controller parameters θ by name (class-K rates in 1/s, and ``k`` for a CLF), input bounds
    ``{input: [lo, hi]}`` (numbers, ``±.inf`` for an open side, or for expression systems
    expressions in t, x and the constants), norm bounds ``[{inputs: [a, b], max: c}]``
    (‖(u_a, u_b)‖₂ ≤ c, a second-order cone, so that the controller is an SOCP), the
    QP backend, and an optional robustness margin
    ε ≥ 0 in every CBF row (ḣ ≥ −α κ(h) + ε; with ``tune_margin`` it is a parameter, ``margin``,
    that adaptation tunes in 0 ≤ ε ≤ ``margin_max``)."""

    params: dict[str, NonNegFloat] = Field(default_factory=dict)
    input_bounds: dict[str, tuple[BoundValue, BoundValue]] = Field(default_factory=dict)
    input_norm_bounds: list[NormBoundConfig] | None = None  # unset: not in the dumped config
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
    signals: dict[str, Expression] | None = None  # run-time signal -> s(t, x), :mod:`.signals`
    figures: FiguresConfig = Field(default_factory=FiguresConfig)  # formats, :mod:`.figures`
    _block: Any = PrivateAttr(default=None)
    _sweep_problems: list[str] = PrivateAttr(default_factory=list)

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
        head, problems, spec, block_data = _split_blocks(data, set(cls.model_fields))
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
            found = head + problems_of(exc) + problems
            raise ConfigError(found + [p for p in names if p not in found]) from None
        if head or problems:
            raise ConfigError(head + problems)
        model._block = block
        problems = _resolve(model)
        if not problems and model.sweep is not None:
            problems = _sweep_problems(model)
        if problems:
            raise ConfigError(problems)
        return model

    @property
    def spec(self) -> ScenarioSpec:
        """The registered :class:`~rfggd_cli.config.spec.ScenarioSpec` of ``scenario``."""
        spec = find_scenario(self.scenario)
        assert spec is not None  # validated
        return spec

    @property
    def block(self) -> BaseModel:
        """The scenario's block (defaults filled)."""
        return self._block

    @property
    def sweep_problems(self) -> list[str]:
        """Why the config's sweep block was set aside (:func:`attach_sweep`): the lines a
        command that sweeps refuses it with. Empty when the block is usable or absent, and
        always for a config validated with its sweep block (which refuses such a block)."""
        return list(self._sweep_problems)

    def param_names(self) -> list[str]:
        """The controller parameter names of the scenario, in θ order."""
        return list(self.controller.params)

    def adapt_settings(self) -> AdaptSettings:
        """The settings every adaptation method takes (:meth:`AdaptationConfig.settings`): the
        ``adaptation:`` block, the config's ``seed`` and the ``controller.backend``."""
        return self.adaptation.settings(seed=self.seed, backend=self.controller.backend)


def _split_blocks(data: dict[str, Any], fields: set[str]) -> tuple[list[str], list[str], Any, Any]:
    """Take the scenario block out of ``data`` (in place); returns (the problems with the
    scenario name, which are reported first; those with blocks of other scenarios; the spec or
    None; the raw block or None).

    Keys that are neither fields nor scenario blocks stay in ``data`` (pydantic reports them as
    unknown keys), except, when a ``module:NAME`` reference cannot be loaded, the mappings among
    them: one is the block of the scenario that could not be loaded, and the reference's line is
    the only one said about it.
    """
    scenario = data.get("scenario")
    head: list[str] = []
    spec = None
    unloadable = False
    if isinstance(scenario, str):
        try:
            spec = find_scenario(scenario)
        except ConfigError as exc:
            head += exc.problems
            unloadable = True
        else:
            if spec is None:
                known = scenario_names()
                head.append(
                    f"scenario: unknown scenario {scenario!r}{suggest(scenario, known)}; "
                    f"known scenarios: {', '.join(known)}"
                )
    problems: list[str] = []
    block_data = None
    names = None
    for key in [k for k in data if isinstance(k, str) and k not in fields]:
        if spec is not None and key == spec.name:
            block_data = data.pop(key)
            continue
        names = scenario_names() if names is None else names
        if key in names and data.pop(key) is not None:
            problems.append(f"{key}: block for scenario `{key}`, but scenario is `{scenario}`")
        elif unloadable and isinstance(data.get(key), Mapping):
            data.pop(key)
    return head, problems, spec, block_data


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
    structure = spec.block_problems(block)
    if structure:
        return structure
    defaults = spec.parameters(block)
    problems = _unknown_params(spec, block, config.controller.params)
    problems += signal_problems(spec.name, spec.signal_names(block), config.signals)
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
    for i, nb in enumerate(config.controller.input_norm_bounds or ()):
        if isinstance(nb.max, str) and not spec.expression_bounds:
            problems.append(
                f"controller.input_norm_bounds.{i}.max: expected a number (expressions in t and "
                f"x are for expression systems, `scenario: system`)"
            )
        for name in nb.inputs:
            if name not in inputs:
                problems.append(
                    f"controller.input_norm_bounds.{i}.inputs: {name} is not an input of "
                    f"scenario {spec.name} (expected {', '.join(inputs) or 'none'})"
                    f"{suggest(name, inputs)}"
                )
    if problems:
        return problems
    config.controller.params = {
        name: float(given.get(name, default)) for name, default in defaults.items()
    }
    if config.adaptation.mode is None:
        config.adaptation.mode = spec.default_mode
    a = config.adaptation
    fixed = entry(a.method).variant  # the variant the method fixes, if it fixes one
    if fixed is not None and a.variant not in ("verified", fixed):
        return [
            f"adaptation.variant: {a.variant} contradicts method {a.method} (which is "
            f"variant {fixed}); give one of them"
        ]
    if a.mode == "online" and not a.is_constant() and not a.uses_rfggd():
        return [
            f"adaptation.method: {a.method} runs offline only (online adaptation is RFGGD's); "
            "set adaptation.mode: offline"
        ]
    problems = rate_problems(config.controller.params, spec.rates(block), config.dt)
    problems += _uncertainty_problems(config)
    counts = count_problems(config)
    return problems + counts + (spec.problems(config) if not counts else [])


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


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The resolved config as plain JSON/YAML data (tuples as lists, unset options dropped),
    such that ``parse_config(config_to_dict(c)) == c``. The scenario block follows ``seed``."""
    data = config.model_dump(mode="json", exclude_none=True)
    block = config.block.model_dump(mode="json", exclude_none=True)
    out: dict[str, Any] = {}
    for key, value in data.items():
        out[key] = value
        if key == "seed":
            out[config.spec.name] = block
    return out


def problems_of(exc: ValidationError) -> list[str]:
    """A ValidationError of an experiment config as ``key.path: message`` lines (with
    did-you-mean hints from the experiment model)."""
    return validation_problems(exc, root=ExperimentConfig)


def _cell_problems(data: dict[str, Any]) -> list[str]:
    """Problems of one fully substituted cell config (empty if it validates)."""
    try:
        ExperimentConfig.model_validate(data)
    except ConfigError as exc:
        return exc.problems
    except ValidationError as exc:
        return problems_of(exc)
    return []


def _sweep_problems(config: ExperimentConfig) -> list[str]:
    """The sweep's axes against the rest of the config (:func:`.axes.sweep_problems`)."""
    assert config.sweep is not None
    base = config_to_dict(config)
    base.pop("sweep", None)
    return sweep_problems(
        base, config.sweep.axes, scenario=config.scenario, params=config.param_names(),
        validate=_cell_problems,
    )  # fmt: skip


def attach_sweep(config: ExperimentConfig, data: Any, problems: list[str] | None = None) -> None:
    """Give ``config``, validated without a sweep block, the sweep block ``data`` (None: none):
    its fields, then ``sweep.workers`` against this machine's memory, then its axes against the
    config, each with the lines the validation of the whole config gives for them. A block with
    problems (or with ``problems`` found in it already, such as an integer beyond the float
    range) is set aside: ``config.sweep`` stays None and ``config.sweep_problems`` holds them."""
    if data is None:
        return
    if not problems:
        problems = []
        try:
            sweep = SweepConfig.model_validate(data)
        except ValidationError as exc:
            problems = validation_problems(exc, root=SweepConfig, prefix="sweep")
        else:
            workers = workers_problem("sweep.workers", sweep.workers)
            config.sweep = sweep
            problems = [workers] if workers is not None else _sweep_problems(config)
    if problems:
        config.sweep = None
        config._sweep_problems = list(problems)


__all__ = [
    "MAX_STEPS",
    "ControllerConfig",
    "ExperimentConfig",
    "attach_sweep",
    "config_to_dict",
    "problems_of",
    "rate_problems",
]

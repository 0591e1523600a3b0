"""Experiment configuration: pydantic models of the YAML, ``--set`` overrides, validation.

A config names a registered scenario, the Euler step ``dt`` (s) and the rollout length, the
scenario block (``car:`` or ``leader_follower:``), the controller's class-K parameters θ under
``controller.params``, the adaptation settings and an optional sweep grid.

Parameters listed in a scenario's ``rate_params`` are class-K rates α (1/s). With explicit Euler
steps the discrete CBF condition is h(t+1) ≥ (1 − α Δt) h(t), which only keeps the sign of h
for **0 ≤ α ≤ 1/Δt**; that range is enforced for the configured values and for every sweep
axis over a rate (checked at the axis' extreme points).

Every problem with the input is reported as a :class:`~rfggd_cli.errors.ConfigError` whose
``problems`` are one line each, ``dotted.key.path: message``. Problems found together are
reported together: all field errors at once, then (once the fields are valid) all cross-field
errors at once.

Loading reads YAML with the safe loader extended in two ways: YAML 1.2 floats (``1e-3`` is a
float, not the string PyYAML 1.1 would make of it) and duplicate keys are an error instead of
silently keeping the last one.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from rfggd_cli.errors import ConfigError

__all__ = [
    "SCENARIO_SCHEMAS",
    "AdaptationConfig",
    "AxisSpec",
    "CarConfig",
    "ControllerConfig",
    "ExperimentConfig",
    "LeaderFollowerConfig",
    "ScenarioSchema",
    "SweepConfig",
    "apply_overrides",
    "axis_target",
    "cell_config",
    "config_to_dict",
    "dump_config_yaml",
    "load_config",
    "parse_config",
    "register_scenario_schema",
    "validation_problems",
]

MAX_STEPS = 10_000_000
_RATE_TOL = 1e-9  # relative slack on α·dt ≤ 1, so that α = 1/dt from a linspace passes
_CORNER_AXES_MAX = 6  # check every grid corner when the sweep has at most this many axes

PositiveFloat = Annotated[StrictFloat, Field(gt=0)]
NonNegFloat = Annotated[StrictFloat, Field(ge=0)]
PositiveInt = Annotated[StrictInt, Field(ge=1)]
NonNegInt = Annotated[StrictInt, Field(ge=0)]


class _Model(BaseModel):
    """Base of every config model: unknown keys and NaN/inf are errors, types are strict."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


# --------------------------------------------------------------------------------------------
# Sweep
# --------------------------------------------------------------------------------------------


class AxisSpec(_Model):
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
        if self.values is not None:
            return [float(v) for v in self.values]
        spacing = np.geomspace if self.scale == "log" else np.linspace
        with np.errstate(all="ignore"):
            return [float(v) for v in spacing(self.start, self.stop, self.num)]


_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ucx|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):\d{1,5}$"
)


class SweepConfig(_Model):
    """A parameter grid: axes in config order, the last axis varying fastest."""

    axes: Annotated[dict[str, AxisSpec], Field(min_length=1)]
    scheduler: str | None = None
    workers: PositiveInt | None = None
    chunk_size: PositiveInt = 2500
    max_cells: PositiveInt = 1_000_000

    @field_validator("scheduler")
    @classmethod
    def _check_scheduler(cls, value: str | None) -> str | None:
        if value is not None and not _ADDRESS.match(value):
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
# Controller, adaptation, scenario blocks
# --------------------------------------------------------------------------------------------


class ControllerConfig(_Model):
    """Controller parameters θ by name (class-K rates in 1/s, and ``k`` for the CLF)."""

    params: dict[str, NonNegFloat] = Field(default_factory=dict)
    backend: Literal["fast", "clarabel"] = "fast"


class AdaptationConfig(_Model):
    """RFGGD settings: offline ``iterations`` (car) or online look-ahead ``horizon`` in steps.

    Trust-region radii are in parameter units (1/s).
    """

    method: Literal["rfggd", "none"] = "none"
    variant: Literal["verified", "paper", "unconstrained"] = "verified"
    iterations: NonNegInt = 20
    horizon: NonNegInt = 0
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


class CarConfig(_Model):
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


class LeaderFollowerConfig(_Model):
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
    input_bounds: dict[Literal["v", "omega"], tuple[StrictFloat, StrictFloat]] | None = None

    @field_validator("input_bounds")
    @classmethod
    def _check_bounds(
        cls, value: dict[str, tuple[float, float]] | None
    ) -> dict[str, tuple[float, float]] | None:
        for name, (lo, hi) in (value or {}).items():
            if not lo < hi:
                raise ValueError(f"{name}: expected [lo, hi] with lo < hi, got [{lo:g}, {hi:g}]")
        return value

    @model_validator(mode="after")
    def _check_range(self) -> LeaderFollowerConfig:
        if not self.s_min < self.s_max:
            raise ValueError(
                f"expected s_min < s_max, got s_min = {self.s_min:g}, s_max = {self.s_max:g}"
            )
        return self


# --------------------------------------------------------------------------------------------
# Scenario registry
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioSchema:
    """What the config layer knows about a scenario.

    name: registry key, also the key of the scenario block in the YAML.
    block: model of the scenario block. For the block to be configurable from YAML,
        ``ExperimentConfig`` needs a field of that name; otherwise the defaults are used.
    params: controller parameter names and defaults, in order.
    rate_params: parameters that are class-K rates (1/s): 0 <= p and p*dt <= 1.
    """

    name: str
    description: str
    block: type[BaseModel]
    params: dict[str, float]
    rate_params: tuple[str, ...]

    def __post_init__(self) -> None:
        unknown = [p for p in self.rate_params if p not in self.params]
        if unknown:
            raise ValueError(f"scenario {self.name!r}: rate_params {unknown} are not in params")


SCENARIO_SCHEMAS: dict[str, ScenarioSchema] = {}


def register_scenario_schema(schema: ScenarioSchema, *, replace: bool = False) -> None:
    """Add a scenario to the registry (re-registering an equal schema is a no-op).

    Raises ValueError if another schema of that name is registered and ``replace`` is False.
    """
    existing = SCENARIO_SCHEMAS.get(schema.name)
    if existing is not None and existing != schema and not replace:
        raise ValueError(f"scenario {schema.name!r} is already registered; pass replace=True")
    SCENARIO_SCHEMAS[schema.name] = schema


register_scenario_schema(
    ScenarioSchema(
        name="car",
        description="1-D car between a rear and a slower front vehicle (paper Ex. 2): max u s.t. "
        "two CBFs",
        block=CarConfig,
        params={"a": 3.0, "b": 1.0},
        rate_params=("a", "b"),
    )
)
register_scenario_schema(
    ScenarioSchema(
        name="leader_follower",
        description="unicycle follower keeping a leader in its field of view and range (paper "
        "Ex. 1)",
        block=LeaderFollowerConfig,
        params={"k": 0.1, "alpha1": 0.15, "alpha2": 0.15, "alpha3": 0.15},
        rate_params=("k", "alpha1", "alpha2", "alpha3"),
    )
)


# --------------------------------------------------------------------------------------------
# The experiment
# --------------------------------------------------------------------------------------------


class ExperimentConfig(_Model):
    """A whole experiment. Validation fills the scenario block and missing parameters with
    their defaults, and raises ConfigError for cross-field problems."""

    scenario: str
    dt: PositiveFloat  # s
    steps: Annotated[StrictInt, Field(ge=1, le=MAX_STEPS)]
    seed: Annotated[StrictInt, Field(ge=0, le=2**32 - 1)] = 0
    car: CarConfig | None = None
    leader_follower: LeaderFollowerConfig | None = None
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    adaptation: AdaptationConfig = Field(default_factory=AdaptationConfig)
    sweep: SweepConfig | None = None

    @field_validator("dt")
    @classmethod
    def _check_dt(cls, value: float) -> float:
        if 0 < value < 1e-9:
            raise ValueError(
                f"must be at least 1e-9 s (1/dt bounds the class-K rates), got {value:g}"
            )
        return value

    @model_validator(mode="after")
    def _resolve(self) -> ExperimentConfig:
        problems = _resolve_scenario(self)
        if not problems and self.sweep is not None:
            problems = _sweep_problems(self)
        if problems:
            raise ConfigError(problems)
        return self

    @property
    def scenario_schema(self) -> ScenarioSchema:
        """The registry entry of ``scenario``."""
        return SCENARIO_SCHEMAS[self.scenario]

    @property
    def scenario_block(self) -> BaseModel:
        """The scenario's block (``self.car`` for the car), defaults filled."""
        block = None
        if self.scenario in type(self).model_fields:
            block = getattr(self, self.scenario)
        return block if block is not None else self.scenario_schema.block()


def _suggest(word: str, known: Iterable[str]) -> str:
    """`` (did you mean `x`?)`` for the closest known name, or an empty string."""
    match = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f" (did you mean `{match[0]}`?)" if match else ""


def _scenario_problems(
    scenario: str, blocks: Iterable[str], param_names: Iterable[str]
) -> list[str]:
    """Problems with the scenario name, blocks present and parameter names (no values)."""
    schema = SCENARIO_SCHEMAS.get(scenario)
    if schema is None:
        known = ", ".join(SCENARIO_SCHEMAS)
        return [
            f"scenario: unknown scenario {scenario!r}{_suggest(scenario, SCENARIO_SCHEMAS)}"
            f"; known scenarios: {known}"
        ]
    problems = [
        f"{name}: block for scenario `{name}`, but scenario is `{scenario}`"
        for name in blocks
        if name != scenario and name in SCENARIO_SCHEMAS
    ]
    expected = ", ".join(schema.params)
    for name in param_names:
        if name not in schema.params:
            problems.append(
                f"controller.params.{name}: not a parameter of scenario {scenario} "
                f"(expected {expected}){_suggest(name, schema.params)}"
            )
    return problems


def _rate_problems(params: Mapping[str, float], rates: Iterable[str], dt: float) -> list[str]:
    """Class-K rates outside 0 <= p <= 1/dt (p >= 0 is also checked by the field type)."""
    problems = []
    for name in rates:
        value = params[name]
        if value * dt > 1 + _RATE_TOL:
            problems.append(
                f"controller.params.{name}: {name}·dt = {value * dt:.6g} exceeds 1 (the class-K "
                f"safe range is 0 <= {name} <= 1/dt = {1 / dt:.6g})"
            )
    return problems


def _resolve_scenario(config: ExperimentConfig) -> list[str]:
    """Check the scenario fields; fill the block and missing parameters with defaults."""
    fields = type(config).model_fields
    present = [
        name for name in fields if name in SCENARIO_SCHEMAS and getattr(config, name) is not None
    ]
    problems = _scenario_problems(config.scenario, present, config.controller.params)
    if problems:
        return problems
    schema = SCENARIO_SCHEMAS[config.scenario]
    if schema.name in fields and getattr(config, schema.name) is None:
        setattr(config, schema.name, schema.block())
    given = config.controller.params
    config.controller.params = {
        name: float(given.get(name, default)) for name, default in schema.params.items()
    }
    return _rate_problems(config.controller.params, schema.rate_params, config.dt)


def _raw_scenario_problems(data: Mapping[Any, Any]) -> list[str]:
    """The name-level scenario checks on raw data, for when field validation already failed."""
    scenario = data.get("scenario")
    if not isinstance(scenario, str):
        return []
    blocks = [key for key, value in data.items() if isinstance(key, str) and value is not None]
    controller = data.get("controller")
    params = controller.get("params") if isinstance(controller, Mapping) else None
    names = [key for key in params if isinstance(key, str)] if isinstance(params, Mapping) else []
    return _scenario_problems(scenario, blocks, names)


# --------------------------------------------------------------------------------------------
# Sweep axes: targets and range checks
# --------------------------------------------------------------------------------------------

PathKey = tuple[str | int, ...]


def _numeric_paths(node: Any, prefix: str = "") -> list[str]:
    """Dotted paths of every numeric leaf of a plain dict/list tree."""
    if isinstance(node, Mapping):
        items: Iterable[tuple[Any, Any]] = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        is_number = isinstance(node, int | float) and not isinstance(node, bool)
        return [prefix] if is_number and prefix else []
    return [
        path
        for key, child in items
        for path in _numeric_paths(child, f"{prefix}.{key}" if prefix else str(key))
    ]


def _lookup(tree: Any, path: PathKey) -> Any:
    """Value at ``path`` in a plain dict/list tree (KeyError/IndexError/TypeError if absent)."""
    node = tree
    for key in path:
        node = node[key]
    return node


def _resolve_axis(name: str, schema: ScenarioSchema, base: dict[str, Any]) -> PathKey:
    """The config path an axis sets; raises ConfigError naming the axis if there is none."""
    if name in schema.params:
        return ("controller", "params", name)
    where = f"sweep.axes.{name}"
    parts = name.split(".")
    if parts[0] == "sweep":
        raise ConfigError(f"{where}: cannot sweep over the sweep block itself")
    path: list[str | int] = []
    node: Any = base
    for part in parts:
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            path.append(int(part))
        elif isinstance(node, Mapping) and part in node:
            path.append(part)
        else:
            known = [
                *schema.params,
                *(
                    p
                    for p in _numeric_paths(base)
                    if p.split(".")[0] not in ("controller", "sweep")
                ),
            ]
            raise ConfigError(
                f"{where}: neither a parameter of scenario {schema.name} "
                f"({', '.join(schema.params)}) nor a numeric config path{_suggest(name, known)}"
            )
        node = _lookup(base, tuple(path))
    if isinstance(node, bool) or not isinstance(node, int | float):
        raise ConfigError(f"{where}: `{name}` is not numeric (its value is {node!r})")
    return tuple(path)


def _coerce_point(name: str, current: Any, points: Sequence[float]) -> list[float | int]:
    """Points as ints for an integer field (all must be integral), as floats otherwise."""
    if not isinstance(current, int):
        return list(points)
    bad = [p for p in points if not float(p).is_integer()]
    if bad:
        raise ConfigError(
            f"sweep.axes.{name}: the field takes integers, but the axis has "
            f"non-integer points (e.g. {bad[0]:g})"
        )
    return [int(p) for p in points]


def _with_value(base: dict[str, Any], path: PathKey, value: Any) -> dict[str, Any]:
    """A deep copy of ``base`` with the leaf at ``path`` replaced."""
    data = copy.deepcopy(base)
    _lookup(data, path[:-1])[path[-1]] = value
    return data


def _cell_problems(data: dict[str, Any]) -> list[str]:
    """Problems of one fully substituted cell config (empty if it validates)."""
    try:
        ExperimentConfig.model_validate(data)
    except ConfigError as exc:
        return exc.problems
    except ValidationError as exc:
        return validation_problems(exc)
    return []


def _sweep_problems(config: ExperimentConfig) -> list[str]:
    """Axis targets must exist and be numeric, and each axis' extreme points must give a valid
    config (then every grid corner, for a few axes)."""
    assert config.sweep is not None
    base = config_to_dict(config)
    base.pop("sweep", None)
    problems: list[str] = []
    extremes: dict[str, tuple[PathKey, list[float | int]]] = {}
    seen: dict[PathKey, str] = {}
    for name, axis in config.sweep.axes.items():
        try:
            path = _resolve_axis(name, config.scenario_schema, base)
            if path in seen:
                raise ConfigError(f"sweep.axes.{name}: sets the same value as axis `{seen[path]}`")
            seen[path] = name
            points = _coerce_point(name, _lookup(base, path), axis.points())
        except ConfigError as exc:
            problems.extend(exc.problems)
            continue
        ends = sorted({min(points), max(points)})
        extremes[name] = (path, ends)
        for value in ends:
            problems.extend(
                f"sweep.axes.{name}: point {value:g} gives {p}"
                for p in _cell_problems(_with_value(base, path, value))
            )
    if not problems and 2 <= len(extremes) <= _CORNER_AXES_MAX:
        problems = _corner_problems(base, extremes)
    return problems


def _corner_problems(
    base: dict[str, Any], extremes: Mapping[str, tuple[PathKey, list[float | int]]]
) -> list[str]:
    """Problems of the first grid corner (all axes at an extreme) that does not validate."""
    names = list(extremes)
    for corner in itertools.product(*(ends for _, ends in extremes.values())):
        data = copy.deepcopy(base)
        for name, value in zip(names, corner, strict=True):
            path = extremes[name][0]
            _lookup(data, path[:-1])[path[-1]] = value
        found = _cell_problems(data)
        if found:
            at = ", ".join(f"{n}={v:g}" for n, v in zip(names, corner, strict=True))
            return [f"sweep.axes: grid corner ({at}) gives {p}" for p in found]
    return []


def axis_target(config: ExperimentConfig, axis: str) -> str:
    """Dotted config path an axis name sets (``a`` -> ``controller.params.a``)."""
    path = _resolve_axis(axis, config.scenario_schema, config_to_dict(config))
    return ".".join(str(key) for key in path)


def cell_config(config: ExperimentConfig, values: Mapping[str, float]) -> ExperimentConfig:
    """The config of one grid cell: each axis value (keyed by axis name) substituted, integral
    floats turned into ints for integer fields, and the sweep block removed."""
    data = config_to_dict(config)
    data.pop("sweep", None)
    for name, value in values.items():
        path = _resolve_axis(name, config.scenario_schema, data)
        point = _coerce_point(name, _lookup(data, path), [value])[0]
        _lookup(data, path[:-1])[path[-1]] = point
    return parse_config(data)


# --------------------------------------------------------------------------------------------
# Pydantic errors -> one line per problem
# --------------------------------------------------------------------------------------------

_EXPECTED = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "string_type": "expected a string",
    "dict_type": "expected a mapping",
    "model_type": "expected a mapping",
    "model_attributes_type": "expected a mapping",
    "list_type": "expected a list",
    "tuple_type": "expected a list",
    "invalid_key": "keys must be strings",
}
_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}
_KINDS = {
    bool: "boolean",
    int: "integer",
    float: "number",
    str: "string",
    list: "list",
    dict: "mapping",
    type(None): "null",
}


def _describe(value: Any) -> str:
    """A short description of a user value: ``string 'abc'``, ``number nan``, ``null``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{_KINDS.get(type(value), type(value).__name__)} {text}"


def _unwrap(tp: Any) -> Any:
    """Strip Annotated and Optional from a type annotation."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _child_type(tp: Any, key: Any) -> Any:
    """Type of ``tp[key]`` for config models, dicts, lists and tuples (None if unknown)."""
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        field = tp.model_fields.get(key) if isinstance(key, str) else None
        return field.annotation if field is not None else None
    args = typing.get_args(tp)
    origin = typing.get_origin(tp)
    if origin is dict and len(args) == 2:
        return args[1]
    if origin in (list, tuple) and args:
        return args[0]
    return None


def _known_keys(loc: Sequence[Any]) -> list[str]:
    """Field names of the config model at ``loc`` (for did-you-mean hints)."""
    tp: Any = ExperimentConfig
    for key in loc:
        tp = _child_type(tp, key)
        if tp is None:
            return []
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return []


def _error_message(error: Mapping[str, Any]) -> str:
    """One pydantic error as a message in the project's style."""
    kind, msg, ctx = error["type"], error["msg"], error.get("ctx") or {}
    value = error.get("input")
    if kind == "extra_forbidden":
        loc = error["loc"]
        return "unknown key" + _suggest(str(loc[-1]), _known_keys(loc[:-1]))
    if kind == "missing":
        return "required key missing"
    if kind in ("value_error", "assertion_error"):
        return msg.split(", ", 1)[1] if ", " in msg else msg
    if kind == "finite_number":
        return f"must be a finite number, got {_describe(value)}"
    if kind in _BOUNDS:
        bound = next(iter(ctx.values()), "?")
        shown = f"{bound:g}" if isinstance(bound, float) else str(bound)
        return f"must be {_BOUNDS[kind]} {shown}, got {_describe(value)}"
    if kind == "literal_error":
        return f"expected {ctx.get('expected', '?')}, got {_describe(value)}"
    if kind == "too_short" and "min_length" in ctx:
        return f"expected at least {ctx['min_length']} item(s), got {ctx.get('actual_length')}"
    if kind == "too_long" and "max_length" in ctx:
        return f"expected at most {ctx['max_length']} item(s), got {ctx.get('actual_length')}"
    return f"{_EXPECTED.get(kind, msg)}, got {_describe(value)}"


def validation_problems(exc: ValidationError) -> list[str]:
    """A pydantic ValidationError as ``dotted.key.path: message`` lines."""
    lines: list[str] = []
    for error in exc.errors(include_url=False):
        loc = [key for key in error["loc"] if key != "[key]"]
        message = _error_message(error)
        if error["type"] == "missing" and loc and isinstance(loc[-1], int):
            loc, message = loc[:-1], f"too few items, got {_describe(error.get('input'))}"
        line = f"{'.'.join(str(key) for key in loc) or '<top level>'}: {message}"
        if line not in lines:
            lines.append(line)
    return lines


# --------------------------------------------------------------------------------------------
# YAML, overrides, loading, dumping
# --------------------------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """Safe loader with YAML 1.2 floats (``1e-3``) and errors on duplicate keys."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                    continue
                key = self.construct_object(key_node)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found duplicate key {key!r}",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _yaml_problem(exc: Exception) -> str:
    """A YAML error as ``not valid YAML (line L, column C): problem``."""
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem_mark is not None:
        mark = exc.problem_mark
        return f"not valid YAML (line {mark.line + 1}, column {mark.column + 1}): {exc.problem}"
    detail = " ".join(str(exc).split())
    return f"not valid YAML: {detail}"


def _load_yaml(text: str) -> Any:
    """Parse one YAML document with the project loader (raises YAML or builtin errors)."""
    return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass


def _parse_value(override: str, text: str) -> Any:
    """The value of an override, parsed as YAML."""
    try:
        return _load_yaml(text)
    except (yaml.YAMLError, ValueError, TypeError, OverflowError, RecursionError) as exc:
        raise ConfigError(f"--set {override}: the value is {_yaml_problem(exc)}") from None


def _split_key(override: str, key: str) -> list[str]:
    """Dotted key -> parts; a sweep axis name may itself be dotted (``sweep.axes.car.x0.num``)."""
    parts = key.split(".")
    if not key or any(not part for part in parts):
        raise ConfigError(
            f"--set {override}: expected KEY=VALUE with a dotted KEY like "
            "car.x0, got an empty key part"
        )
    if parts[:2] == ["sweep", "axes"] and len(parts) > 3:
        rest = parts[2:]
        if rest[-1] in AxisSpec.model_fields:
            return ["sweep", "axes", ".".join(rest[:-1]), rest[-1]]
        return ["sweep", "axes", ".".join(rest)]
    return parts


def _apply_one(data: dict[Any, Any], override: str) -> None:
    """Apply one ``dotted.key=value`` override in place."""
    if not isinstance(override, str) or "=" not in override:
        raise ConfigError(f"--set {override}: expected KEY=VALUE (e.g. --set car.x0=0.1)")
    key, _, text = override.partition("=")
    parts = _split_key(override, key.strip())
    value = _parse_value(override, text)
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            index: Any = int(part)
        elif isinstance(node, dict):
            index = part
        else:
            where = ".".join(parts[:depth])
            raise ConfigError(f"--set {override}: `{where}` is {_describe(node)}, not a mapping")
        if last:
            node[index] = value
        else:
            if isinstance(node, dict) and node.get(index) is None:
                node[index] = {}
            node = node[index]


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``dotted.key=value`` override applied in order.

    Values are parsed as YAML; missing intermediate mappings are created; an existing list can
    be indexed (``leader_follower.follower_start.1=0.5``). Raises ConfigError naming the
    override if it has no ``=``, an empty key part, or descends into a scalar.
    """
    result = copy.deepcopy(dict(data))
    if isinstance(overrides, str):
        overrides = [overrides]
    for override in overrides:
        _apply_one(result, override)
    return result


def _plain(node: Any) -> Any:
    """Deep copy of a mapping/sequence tree into plain dicts and lists."""
    if isinstance(node, Mapping):
        return {key: _plain(value) for key, value in node.items()}
    if isinstance(node, list | tuple):
        return [_plain(value) for value in node]
    return node


def _kind(data: Any) -> str:
    return _KINDS.get(type(data), type(data).__name__)


def parse_config(
    data: Mapping[str, Any], overrides: Sequence[str] = (), *, source: str = "<config>"
) -> ExperimentConfig:
    """Validate a config mapping (after applying ``overrides``) into an ExperimentConfig.

    Raises ConfigError with one ``key.path: message`` line per problem.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: top level must be a mapping, got {_kind(data)}")
    try:
        raw = apply_overrides(_plain(data), overrides)
        try:
            return ExperimentConfig.model_validate(raw)
        except ValidationError as exc:
            problems = validation_problems(exc)
            extra = [p for p in _raw_scenario_problems(raw) if p not in problems]
            raise ConfigError(problems + extra) from exc
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply (recursive YAML aliases?)") from None
    except (TypeError, ValueError, ArithmeticError) as exc:
        raise ConfigError(f"{source}: cannot be validated: {type(exc).__name__}: {exc}") from exc


def _read_text(path: Path) -> str:
    """The file's text (UTF-8, BOM allowed); ConfigError on any problem."""
    try:
        return path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, expected a YAML file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ConfigError(f"{path}: cannot read: {reason}") from None


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> ExperimentConfig:
    """Read a YAML config file, apply ``--set`` overrides and validate it."""
    path = Path(path)
    text = _read_text(path)
    try:
        data = _load_yaml(text)
    except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
        raise ConfigError(f"{path}: {_yaml_problem(exc)}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid YAML: nested too deeply") from None
    if data is None:
        raise ConfigError(f"{path}: top level must be a mapping, but the file is empty")
    return parse_config(data, overrides, source=str(path))


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The resolved config as plain JSON/YAML data (tuples as lists, unset options dropped),
    such that ``parse_config(config_to_dict(c)) == c``."""
    return config.model_dump(mode="json", exclude_none=True)


def dump_config_yaml(config: ExperimentConfig) -> str:
    """The resolved config as YAML, keys in the models' field order."""
    return yaml.safe_dump(
        config_to_dict(config), sort_keys=False, allow_unicode=True, default_flow_style=False
    )

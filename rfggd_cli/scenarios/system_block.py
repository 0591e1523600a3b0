"""The ``system:`` block of ``scenario: system`` (:mod:`rfggd_cli.scenarios.system`): its config
models (the system, its barriers, CLFs and their ``robust`` rows) and the checks of its names and
shapes that need no symbolic work."""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    PositiveFloat,
    StrictFloat,
    StrictInt,
    StrictStr,
    field_validator,
    model_validator,
)

from rfggd_cli.config.base import ConfigModel, Expression
from rfggd_cli.control.certificates import CLASS_K
from rfggd_cli.errors import suggest

Expr = Expression  # the text of an expression, or a number
Name = Annotated[StrictStr, Field(min_length=1, max_length=64)]
Number = StrictFloat | StrictInt


class RobustConfig(ConfigModel):
    """``robust: {sigma: σ}``: the row covers a worst-case model error of size σ(t, x) ≥ 0,
    h_G − G z ≥ σ ‖(1, u)‖₂ (a second-order cone; :mod:`rfggd_cli.control.cbf_clf_qp`)."""

    sigma: Expr

    @field_validator("sigma")
    @classmethod
    def _size(cls, value: Any) -> Any:
        if not isinstance(value, str) and value < 0:
            raise ValueError(f"expected a size of the error, ≥ 0, got {value:g}")
        return value


class DrawConfig(ConfigModel):
    """``draw:``: how the scene figure draws a barrier whose h is not a disc or a half-plane in
    the plane (:mod:`rfggd_cli.control.scene`): ``disc: [cx, cy, r]`` (an obstacle),
    ``half_plane: [nx, ny, d]`` (safe where nx·x + ny·y + d ≥ 0) or ``hide: true``."""

    disc: tuple[Number, Number, PositiveFloat] | None = None  # cx, cy, r
    half_plane: tuple[Number, Number, Number] | None = None  # nx, ny, d
    hide: bool = False

    @model_validator(mode="after")
    def _one(self) -> DrawConfig:
        given = [k for k in ("disc", "half_plane") if getattr(self, k) is not None]
        given += ["hide"] if self.hide else []
        if len(given) != 1:
            raise ValueError(f"expected one of disc, half_plane, hide, got {given or 'none'}")
        return self


class PlaneConfig(ConfigModel):
    """``plane: {x, y, heading}``: the states that are a position in the plane (and a heading
    angle in radians), for the scene figure (``scene.png``, :mod:`rfggd_cli.plots.scene`)."""

    x: Name
    y: Name
    heading: Name | None = None


class BarrierConfig(ConfigModel):
    """A control barrier function h(t, x) ≥ 0 and the name(s) of its rate parameter(s)."""

    name: Name
    h: Expr
    rate: Name | Annotated[list[Name], Field(min_length=1)]
    class_k: Literal[CLASS_K] = "linear"  # type: ignore[valid-type]
    robust: RobustConfig | None = None  # unset: not in the dumped config
    draw: DrawConfig | None = None  # the scene figure's shape, where h's own is not found

    @property
    def rates(self) -> tuple[str, ...]:
        return (self.rate,) if isinstance(self.rate, str) else tuple(self.rate)


class CLFConfig(ConfigModel):
    """A control Lyapunov function V(t, x) with rate k and slack weight (cost weight·δ²)."""

    name: Name
    V: Expr
    rate: Name
    slack_weight: PositiveFloat = 1.0
    robust: RobustConfig | None = None  # unset: not in the dumped config


class SystemConfig(ConfigModel):
    """The ``system:`` block (see the module docstring)."""

    name: Name | None = None  # shown in titles and metrics (default: "system")
    states: Annotated[list[Name], Field(min_length=1)]
    inputs: Annotated[list[Name], Field(min_length=1)]
    constants: dict[str, StrictFloat | StrictInt] = Field(default_factory=dict)
    x0: Annotated[list[StrictFloat | StrictInt], Field(min_length=1)]
    f: Annotated[list[Expr], Field(min_length=1)]
    g: Annotated[list[list[Expr]], Field(min_length=1)]
    barriers: list[BarrierConfig] = Field(default_factory=list)
    clfs: list[CLFConfig] = Field(default_factory=list)
    cost: Expr | None = None
    reward: Expr | None = None
    signals: list[Name] = Field(default_factory=list)  # run-time signals (module docstring)
    plane: PlaneConfig | None = None  # the scene figure's plane (unset: no scene)
    units: dict[Name, Annotated[StrictStr, Field(min_length=1, max_length=32)]] = Field(
        default_factory=dict
    )  # {state or input: unit}: the figures' axis labels, one unit per axis

    def rate_names(self) -> list[str]:
        """Parameter names in the order they first appear (barriers, then CLFs)."""
        names = [r for b in self.barriers for r in b.rates] + [c.rate for c in self.clfs]
        return list(dict.fromkeys(names))


def structure_problems(block: SystemConfig) -> list[str]:
    """Names and shapes (expressions are checked when the system is derived); the messages
    start with the key inside the block (``x0: …``)."""
    problems = []
    declared: dict[str, str] = {}
    groups = (
        ("states", block.states),
        ("inputs", block.inputs),
        ("constants", list(block.constants)),
        ("signals", block.signals),
        ("barriers", [b.name for b in block.barriers]),
        ("clfs", [c.name for c in block.clfs]),
    )
    for group, names in groups:
        for name in names:
            why = _declared_name_problem(name, declared)
            if why is not None:
                problems.append(f"{group}: {name!r} {why}")
            else:
                declared[name] = group
    n_x, n_u = len(block.states), len(block.inputs)
    if len(block.x0) != n_x:
        problems.append(f"x0: expected {n_x} values (one per state), got {len(block.x0)}")
    if len(block.f) != n_x:
        problems.append(f"f: expected {n_x} expressions (one per state), got {len(block.f)}")
    if len(block.g) != n_x:
        problems.append(f"g: expected {n_x} rows (one per state), got {len(block.g)}")
    for i, row in enumerate(block.g):
        if len(row) != n_u:
            problems.append(f"g.{i}: expected {n_u} entries (one per input), got {len(row)}")
    if not block.barriers and not block.clfs:
        problems.append("barriers: a system needs at least one barrier or CLF")
    if block.name is not None:
        problems += [f"name: {why}" for why in _mathtext_problems(block.name)]
    rates = [(f"barriers.{i}.rate", r) for i, b in enumerate(block.barriers) for r in b.rates]
    rates += [(f"clfs.{i}.rate", c.rate) for i, c in enumerate(block.clfs)]
    for key, name in rates:
        from rfggd_cli.expressions import name_problem  # sympy: where a system is checked

        why = name_problem(name)
        if why is not None:
            problems.append(f"{key}: rate {name!r} {why}")
        elif name in declared:
            problems.append(
                f"{key}: rate {name!r} is also the name of one of the {declared[name]}; a rate "
                "needs a name of its own (the rows would read ambiguously)"
            )
    problems += _plane_problems(block)
    return problems or _unit_problems(block)  # units of names that are wrong: said after them


def _unit_problems(block: SystemConfig) -> list[str]:
    """``units:`` names states, signals and inputs, in text a figure can draw."""
    names = [*block.states, *block.signals, *block.inputs]
    out = []
    for name, unit in block.units.items():
        if name not in names:
            out.append(f"units.{name}: {name!r} is not a state or an input (they are: "
                       f"{', '.join(names)}){suggest(name, names)}")  # fmt: skip
        out += [f"units.{name}: {why}" for why in _mathtext_problems(unit)]
    return out


def _plane_problems(block: SystemConfig) -> list[str]:
    """``plane:`` names two distinct states (and a heading state)."""
    plane = block.plane
    if plane is None:
        return []
    out = []
    for key in ("x", "y", "heading"):
        name = getattr(plane, key)
        if name is not None and name not in block.states:
            out.append(f"plane.{key}: {name!r} is not a state (the states: "
                       f"{', '.join(block.states)}){suggest(name, block.states)}")  # fmt: skip
    if plane.x == plane.y:
        out.append(f"plane.y: expected a state other than plane.x ({plane.x!r})")
    return out


def _declared_name_problem(name: str, declared: Mapping[str, str]) -> str | None:
    """Why ``name`` cannot be declared next to the names ``declared`` so far (name -> group)."""
    from rfggd_cli.expressions import name_problem  # sympy: where a system is checked

    why = name_problem(name)
    normal = unicodedata.normalize("NFKC", name)
    if why is not None and normal != name and normal in declared:
        also = declared[normal]
        return f"is read as {normal!r} by Python (Unicode NFKC), declared already in {also}"
    if why is None and name in declared:
        return f"is declared twice (also in {declared[name]})"
    return why


def _mathtext_problems(text: str) -> list[str]:
    """Why the figures could not draw ``text`` in a title: matplotlib reads a text with an even
    number (> 0) of unescaped ``$`` as mathtext, and a formula it cannot parse fails the drawing
    after the whole computation; so it is checked here, with matplotlib's own parser."""
    dollars = len(re.findall(r"(?<!\\)\$", text))
    if dollars == 0 or dollars % 2:
        return []
    from matplotlib.mathtext import MathTextParser  # ~0.3 s: only for a name with formulas

    try:
        MathTextParser("path").parse(text)
    except ValueError as exc:
        at = re.search(r"at char (\d+)", str(exc))
        where = f" (at character {int(at.group(1)) + 1})" if at else ""
        return [
            f"is not valid matplotlib mathtext{where}, which every figure title would fail on; "
            "write \\$ for a dollar sign"
        ]
    return []


__all__ = ["BarrierConfig", "CLFConfig", "DrawConfig", "Expr", "Name", "PlaneConfig",
           "RobustConfig", "SystemConfig", "structure_problems"]  # fmt: skip

"""Sweep axes: what config value an axis sets, and whether the grid's extreme points validate.

An axis name is a controller parameter (``a`` sets ``controller.params.a``) or a dotted path to
a numeric config value (``car.x0``, ``adaptation.horizon``, ``controller.params.a``). A sweep is
checked at the extreme points of every axis and, for a few axes, at every grid corner, so a
rate axis that leaves 0 ≤ α ≤ 1/Δt or an integer field given fractional points is refused
before any cell runs.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from rfggd_cli.errors import ConfigError, suggest

if TYPE_CHECKING:
    from rfggd_cli.config.sweep import AxisSpec

Validate = Callable[[dict[str, Any]], list[str]]  # config data -> its problems (none: valid)

CORNER_AXES_MAX = 6  # check every grid corner when the sweep has at most this many axes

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


def lookup(tree: Any, path: PathKey) -> Any:
    """Value at ``path`` in a plain dict/list tree (KeyError/IndexError/TypeError if absent)."""
    node = tree
    for key in path:
        node = node[key]
    return node


def resolve_axis(name: str, scenario: str, params: Sequence[str], base: dict[str, Any]) -> PathKey:
    """The config path an axis sets; raises ConfigError naming the axis if there is none.

    scenario, params: the scenario's name and parameter names; base: the config as plain data.
    """
    if name in params:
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
                *params,
                *(
                    p
                    for p in _numeric_paths(base)
                    if p.split(".")[0] not in ("controller", "sweep")
                ),
            ]
            raise ConfigError(
                f"{where}: neither a parameter of scenario {scenario} "
                f"({', '.join(params)}) nor a numeric config path{suggest(name, known)}"
            )
        node = lookup(base, tuple(path))
    if isinstance(node, bool) or not isinstance(node, int | float):
        raise ConfigError(f"{where}: `{name}` is not numeric (its value is {node!r})")
    return tuple(path)


def coerce_points(name: str, current: Any, points: Sequence[float]) -> list[float | int]:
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
    lookup(data, path[:-1])[path[-1]] = value
    return data


def sweep_problems(
    base: dict[str, Any], axes: Mapping[str, AxisSpec], *, scenario: str,
    params: Sequence[str], validate: Validate,
) -> list[str]:  # fmt: skip
    """Axis targets must exist and be numeric, and each axis' extreme points must give a valid
    config (then every grid corner, for a few axes). base: the config without its sweep block,
    as plain data; scenario, params: its scenario and parameter names; validate: the problems of
    a config given as plain data."""
    problems: list[str] = []
    extremes: dict[str, tuple[PathKey, list[float | int]]] = {}
    seen: dict[PathKey, str] = {}
    for name, axis in axes.items():
        try:
            path = resolve_axis(name, scenario, params, base)
            if path in seen:
                raise ConfigError(f"sweep.axes.{name}: sets the same value as axis `{seen[path]}`")
            seen[path] = name
            points = coerce_points(name, lookup(base, path), axis.points())
        except ConfigError as exc:
            problems.extend(exc.problems)
            continue
        ends = sorted({min(points), max(points)})
        extremes[name] = (path, ends)
        for value in ends:
            problems.extend(
                f"sweep.axes.{name}: point {value:g} gives {p}"
                for p in validate(_with_value(base, path, value))
            )
    if not problems and 2 <= len(extremes) <= CORNER_AXES_MAX:
        problems = _corner_problems(base, extremes, validate)
    return problems


def _corner_problems(
    base: dict[str, Any], extremes: Mapping[str, tuple[PathKey, list[float | int]]],
    validate: Validate,
) -> list[str]:  # fmt: skip
    """Problems of the first grid corner (all axes at an extreme) that does not validate."""
    names = list(extremes)
    for corner in itertools.product(*(ends for _, ends in extremes.values())):
        data = copy.deepcopy(base)
        for name, value in zip(names, corner, strict=True):
            path = extremes[name][0]
            lookup(data, path[:-1])[path[-1]] = value
        found = validate(data)
        if found:
            at = ", ".join(f"{n}={v:g}" for n, v in zip(names, corner, strict=True))
            return [f"sweep.axes: grid corner ({at}) gives {p}" for p in found]
    return []


__all__ = ["coerce_points", "lookup", "resolve_axis", "sweep_problems"]

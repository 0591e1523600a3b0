r"""An expression system as written in a config, and the problems found while deriving it.

:class:`SystemSource` is what :mod:`rfggd_cli.scenarios.system` hands to
:func:`rfggd_cli.control.symbolic.compile_system`: the texts (or numbers) of f, g, the barriers,
the CLFs, the cost, the reward and the input bounds, each with the config key its messages
name, and the run-time signals with the expressions s(t, x) they follow in a run (where
given). Every problem is one ``key.path: message`` line (:class:`Collector`), raised together
as :class:`SystemErrors`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import sympy

from rfggd_cli.expressions import ExpressionError, parse_expression


@dataclass(frozen=True)
class BarrierSource:
    """A barrier as written: ``h`` (text or number), rate name(s), class-K family, config key."""

    name: str
    h: str | float
    rates: tuple[str, ...]
    class_k: str
    key: str  # where it is in the config, for messages (e.g. system.barriers.0)
    sigma: str | float | None = None  # robust: the model error's size σ(t, x) (a cone row)


@dataclass(frozen=True)
class CLFSource:
    """A Lyapunov function as written."""

    name: str
    V: str | float
    rate: str
    slack_weight: float
    key: str
    sigma: str | float | None = None  # robust: the model error's size σ(t, x) (a cone row)


@dataclass(frozen=True)
class SystemSource:
    """A system as written in a config; ``key`` prefixes every message (e.g. ``system``)."""

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    constants: tuple[tuple[str, float], ...]
    f: tuple[str | float, ...]
    g: tuple[tuple[str | float, ...], ...]
    barriers: tuple[BarrierSource, ...]
    clfs: tuple[CLFSource, ...]
    cost: str | float | None
    reward: str | float | None
    bounds: tuple[tuple[str, str | float, str | float], ...]  # (input, lo, hi)
    key: str = "system"
    bounds_key: str = "controller.input_bounds"
    param_order: tuple[str, ...] = ()
    signals: tuple[str, ...] = ()  # run-time signals: inputs to the controller, after the states
    signal_values: tuple[tuple[str, str | float], ...] = ()  # (signal, s(t, x)) where given
    signals_key: str = "signals"  # the block of signal_values, for messages
    norm_bounds: tuple[tuple[tuple[str, ...], str | float], ...] = ()  # (inputs, max) each
    norm_bounds_key: str = "controller.input_norm_bounds"


@dataclass
class Row:
    """One derived QP row, for ``rfggd validate``: G (per input) and h as sympy expressions."""

    name: str
    note: str
    G: list[sympy.Expr]
    h: sympy.Expr


class SystemErrors(Exception):
    """Problems found while deriving a system: one ``key.path: message`` line each."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = problems


class Collector:
    """Parses expressions, keeping a problem line for each that does not parse."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def parse(self, key: str, value: Any, names: Mapping[str, sympy.Expr]) -> sympy.Expr | None:
        try:
            return parse_expression(value, names)
        except ExpressionError as exc:
            self.problems.append(f"{key}: {exc}")
            return None


__all__ = ["BarrierSource", "CLFSource", "Collector", "Row", "SystemErrors", "SystemSource"]

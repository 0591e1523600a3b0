r"""The symbols of an expression system and the derivatives its rows are made of.

With states x, inputs u, constants c, the time t and the parameters θ (sympy dummies):

* drift and input Lie derivatives of a function φ(t, x):  Dφ = ∂φ/∂t + ∇φ·f,  L_gφ = ∇φ·g;
* "identically zero" (a barrier's relative degree is the first order whose L_g does not
  vanish) is decided by evaluating at random points first (a nonzero value settles it), then by
  ``sympy.simplify``; an expression that stays numerically zero at every sample point counts as
  zero (:class:`ZeroTest`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy

from rfggd_cli.control.compiled import SAFE_NAMESPACE, complex_safe

ZERO_TOL = 1e-12  # |value| / (1 + scale) below this at a sample point is "zero there"
SAMPLE_POINTS = 5  # random points of the numerical zero test
SAMPLE_SEED = 20220523  # fixed: the same system always gives the same decision


@dataclass
class Symbols:
    """The symbols of a system: t, states, inputs, constants, parameters (θ, as dummies)."""

    t: sympy.Symbol
    states: list[sympy.Symbol]
    inputs: list[sympy.Symbol]
    constants: list[sympy.Symbol]
    params: dict[str, sympy.Dummy] = field(default_factory=dict)

    def param(self, name: str) -> sympy.Dummy:
        if name not in self.params:
            self.params[name] = sympy.Dummy(name, real=True)
        return self.params[name]

    def table(self, *, inputs: bool) -> dict[str, sympy.Symbol]:
        """Names an expression may use: t, states, constants (and inputs if ``inputs``)."""
        names = {"t": self.t}
        names.update({s.name: s for s in self.states})
        names.update({c.name: c for c in self.constants})
        if inputs:
            names.update({u.name: u for u in self.inputs})
        return names


def make_symbols(states: Sequence[str], inputs: Sequence[str], constants: Sequence[str]) -> Symbols:
    real = {"real": True}
    return Symbols(
        sympy.Symbol("t", **real),
        [sympy.Symbol(n, **real) for n in states],
        [sympy.Symbol(n, **real) for n in inputs],
        [sympy.Symbol(n, **real) for n in constants],
    )


def drift(expr: sympy.Expr, sym: Symbols, f: Sequence[sympy.Expr]) -> sympy.Expr:
    """Dφ = ∂φ/∂t + ∇φ·f."""
    return sympy.diff(expr, sym.t) + sum(
        (sympy.diff(expr, x) * fi for x, fi in zip(sym.states, f, strict=True)), sympy.Integer(0)
    )


def input_gain(expr: sympy.Expr, sym: Symbols, g: sympy.Matrix) -> list[sympy.Expr]:
    """L_gφ = ∇φ·g, one entry per input."""
    grad = [sympy.diff(expr, x) for x in sym.states]
    return [
        sum((grad[i] * g[i, j] for i in range(len(grad))), sympy.Integer(0))
        for j in range(g.shape[1])
    ]


class ZeroTest:
    """Decides whether expressions vanish identically (module docstring)."""

    def __init__(self, sym: Symbols, constants: Sequence[float]) -> None:
        rng = np.random.default_rng(SAMPLE_SEED)
        self.points = {s: rng.normal(size=SAMPLE_POINTS) for s in (sym.t, *sym.states)}
        self.points.update(
            {c: np.full(SAMPLE_POINTS, v) for c, v in zip(sym.constants, constants, strict=True)}
        )
        self.sym = sym

    def __call__(self, expr: sympy.Expr) -> bool:
        expr = sympy.sympify(expr)
        if expr.is_zero:
            return True
        free = sorted(expr.free_symbols, key=str)
        pts = dict(self.points)
        rng = np.random.default_rng(SAMPLE_SEED + 1)
        for s in free:
            pts.setdefault(s, rng.uniform(0.5, 2.0, SAMPLE_POINTS))  # parameters
        with np.errstate(all="ignore"):
            fn = sympy.lambdify(free, complex_safe(expr), modules=[SAFE_NAMESPACE, "numpy"])
            values = np.asarray(fn(*(pts[s] for s in free)), dtype=complex) + np.zeros(
                SAMPLE_POINTS
            )
        finite = np.isfinite(values)
        if np.any(np.abs(values[finite]) > ZERO_TOL):
            return False
        return bool(sympy.simplify(expr) == 0) or bool(finite.all())


__all__ = ["Symbols", "ZeroTest", "drift", "input_gain", "make_symbols"]

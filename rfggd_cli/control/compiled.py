r"""Expressions compiled to NumPy, complex-safe: what the expression systems evaluate.

Compiled functions (``sympy.lambdify`` with common-subexpression elimination) take NumPy arrays,
real or **complex**: the sensitivities differentiate them by complex step
(:mod:`rfggd_cli.complex_step`), which needs every function to be complex-analytic. abs, sign and
atan2 are not, so they are compiled in complex-safe forms that are exact for a real value plus an
infinitesimal imaginary part: |z| → z·sign(Re z), sign z → sign(Re z), atan2(y, x) →
atan2(Re y, Re x) + i (Re x Im y − Re y Im x)/((Re x)² + (Re y)²); derivatives of sign (sympy's
DiracDelta) are 0.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy


def _abs(z: Any) -> Any:
    return z * np.sign(np.real(z)) if np.iscomplexobj(z) else np.abs(z)


def _sign(z: Any) -> Any:
    return np.sign(np.real(z))


def _atan2(y: Any, x: Any) -> Any:
    if not (np.iscomplexobj(y) or np.iscomplexobj(x)):
        return np.arctan2(y, x)
    yr, yi, xr, xi = np.real(y), np.imag(y), np.real(x), np.imag(x)
    return np.arctan2(yr, xr) + 1j * (xr * yi - yr * xi) / (xr * xr + yr * yr)


def _zero(z: Any, *_: Any) -> Any:
    return 0.0 * np.real(z)


def _heaviside(z: Any, *_: Any) -> Any:
    return np.heaviside(np.real(z), 0.5)


_SAFE = {
    sympy.Abs: ("csafe_abs", _abs),
    sympy.sign: ("csafe_sign", _sign),
    sympy.atan2: ("csafe_atan2", _atan2),
    sympy.DiracDelta: ("csafe_zero", _zero),
    sympy.Heaviside: ("csafe_heaviside", _heaviside),
}
SAFE_NAMESPACE = {name: fn for name, fn in _SAFE.values()}


def complex_safe(expr: sympy.Expr) -> sympy.Expr:
    """``expr`` with abs, sign, atan2 (and sign's derivatives) replaced by the complex-safe
    functions of the module docstring."""
    for func, (name, _) in _SAFE.items():
        expr = expr.replace(func, sympy.Function(name))
    return expr


@dataclass(frozen=True, eq=False)
class Compiled:
    """Expressions e_k(t, x, θ, c) compiled to one NumPy function.

    ``__call__(t, x, theta, consts)`` takes x (B, n_x), θ (B, n_θ) or None, t a float or (B,),
    consts a sequence of floats (or (B,) arrays) and returns a list of (B,) arrays.
    """

    fn: Callable[..., Any]
    n_x: int
    n_theta: int

    def __call__(self, t: Any, x: Any, theta: Any = None, consts: Sequence[Any] = ()) -> list:
        cols = [x[..., i] for i in range(self.n_x)]
        if self.n_theta:
            cols += [theta[..., j] for j in range(self.n_theta)]
        zero = 0.0 * x[..., 0]
        return [out + zero for out in self.fn(t, *cols, *consts)]


def compile_exprs(
    exprs: Sequence[sympy.Expr],
    t: sympy.Symbol,
    xs: Sequence[sympy.Symbol],
    thetas: Sequence[sympy.Symbol],
    consts: Sequence[sympy.Symbol],
) -> Compiled:
    """Compile expressions in (t, x, θ, c) (see :class:`Compiled`)."""
    safe = [complex_safe(sympy.sympify(e)) for e in exprs]
    fn = sympy.lambdify(
        (t, *xs, *thetas, *consts), safe, modules=[SAFE_NAMESPACE, "numpy"], cse=True
    )
    return Compiled(fn, len(xs), len(thetas))


__all__ = ["SAFE_NAMESPACE", "Compiled", "compile_exprs", "complex_safe"]

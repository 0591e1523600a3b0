r"""The cost and the input-bound rows of an expression system.

The **cost** c(t, x, u), at most quadratic in u: H = ∂²c/∂u² (must be constant in t and x and
positive semidefinite) and l(t, x) = ∂c/∂u at u = 0, so that c = ½uᵀHu + lᵀu + const; the
default cost is ‖u‖². **Bounds** ``{input: (lo, hi)}``: numbers as numbers (±inf: no row),
expressions in t, x and the constants compiled (:mod:`rfggd_cli.control.compiled`); the same for
the **conic rows**: norm bounds' radii and robust rows' σ.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import sympy

from rfggd_cli.control.cbf_clf_qp import BoundRow, NormBoundRow, RobustRow
from rfggd_cli.control.compiled import Compiled
from rfggd_cli.control.expression_parts import ExpressionBound, ExpressionLinearCost
from rfggd_cli.control.lie import Symbols, ZeroTest
from rfggd_cli.control.system_source import Collector, SystemSource

PSD_TOL = 1e-10  # relative: eigenvalues of H above −PSD_TOL·max|eig| are taken as ≥ 0


def cost(
    src: SystemSource,
    sym: Symbols,
    col: Collector,
    const_values: Mapping[sympy.Symbol, float],
    compiled: Callable[..., Compiled],
    zero: ZeroTest,
) -> tuple[tuple[tuple[float, ...], ...] | None, Any]:
    """(H, l) of the cost (module docstring); H None for an LP. Default cost: ‖u‖²."""
    key = f"{src.key}.cost"
    if src.cost is None:
        expr = sum((u**2 for u in sym.inputs), sympy.Integer(0))
    else:
        expr = col.parse(key, src.cost, sym.table(inputs=True))
        if expr is None:
            return None, (0.0,) * len(sym.inputs)
    why = _not_quadratic(expr, sym.inputs, zero)
    if why is not None:
        col.problems.append(f"{key}: {why}")
        return None, (0.0,) * len(sym.inputs)
    H = sympy.hessian(expr, sym.inputs)
    moving = set().union(*(e.free_symbols for e in H)) & {sym.t, *sym.states}
    if moving:
        names = ", ".join(sorted(str(s) for s in moving))
        col.problems.append(
            f"{key}: the quadratic part in u must not depend on t or the state (it depends on "
            f"{names})"
        )
        return None, (0.0,) * len(sym.inputs)
    entries = [_number(e, const_values) for e in H]
    if any(v is None or not np.isfinite(v) for v in entries):
        col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS} (its quadratic part in u)")
        return None, (0.0,) * len(sym.inputs)
    Hn = np.array(entries, dtype=float).reshape(H.shape)
    eig = np.linalg.eigvalsh(0.5 * (Hn + Hn.T)) if Hn.size else np.zeros(0)
    if eig.size and eig.min() < -PSD_TOL * max(1.0, np.abs(eig).max()):
        col.problems.append(
            f"{key}: is not convex in the inputs (its Hessian has eigenvalue {eig.min():.3g})"
        )
        return None, (0.0,) * len(sym.inputs)
    at_zero = {u: 0 for u in sym.inputs}
    lin = [sympy.diff(expr, u).subs(at_zero) for u in sym.inputs]
    hessian = None if not Hn.any() else tuple(tuple(float(v) for v in row) for row in Hn)
    if all(not (e.free_symbols & {sym.t, *sym.states}) for e in lin):
        linear = [_number(e, const_values) for e in lin]
        if any(v is None or not np.isfinite(v) for v in linear):
            col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS} (its linear part in u)")
            return None, (0.0,) * len(sym.inputs)
        return hessian, tuple(float(v) for v in linear)
    return hessian, ExpressionLinearCost(compiled(lin), tuple(const_values.values()))


def bounds(
    src: SystemSource,
    sym: Symbols,
    col: Collector,
    compiled: Callable[..., Compiled],
    consts: tuple[float, ...],
) -> tuple[BoundRow, ...]:
    """Bound rows of ``{input: (lo, hi)}``: numbers as numbers (±inf: no row), expressions in
    t, x and the constants compiled."""
    rows: list[BoundRow] = []
    given = {name: (lo, hi) for name, lo, hi in src.bounds}
    for j, name in enumerate(src.inputs):
        if name not in given:
            continue
        for side, value, index in (("max", given[name][1], 1), ("min", given[name][0], 0)):
            if not isinstance(value, str):
                if (side == "max" and value == np.inf) or (side == "min" and value == -np.inf):
                    continue
                rows.append(BoundRow(j, name, side, float(value)))
                continue
            key = f"{src.bounds_key}.{name}.{index}"
            number = value_of(key, value, sym, col, compiled, consts)
            if number is None:
                continue
            if not callable(number) and (
                (side == "max" and number == np.inf) or (side == "min" and number == -np.inf)
            ):
                continue
            rows.append(BoundRow(j, name, side, number))
    return tuple(rows)


def value_of(
    key: str,
    value: str,
    sym: Symbols,
    col: Collector,
    compiled: Callable[..., Compiled],
    consts: tuple[float, ...],
) -> float | ExpressionBound | None:
    """An expression in t, x and the constants (a bound, a norm bound's radius, a robust row's
    σ): a number where it depends on neither t nor x, else compiled to a function of (t, x);
    None (a problem said at ``key``) where it does not parse or is not a real number."""
    expr = col.parse(key, value, sym.table(inputs=False))
    if expr is None:
        return None
    if expr.free_symbols & {sym.t, *sym.states}:
        return ExpressionBound(compiled([expr]), consts)
    number = _number(expr, dict(zip(sym.constants, consts, strict=True)))
    if number is None:
        col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS}")
    return number


def conic_rows(
    src: SystemSource,
    sym: Symbols,
    col: Collector,
    compiled: Callable[..., Compiled],
    consts: tuple[float, ...],
) -> tuple[tuple[NormBoundRow, ...], tuple[RobustRow, ...]]:
    """The norm bounds ‖u_I‖₂ ≤ c_I(t, x) and the robust rows (σ_j(t, x) of a barrier or CLF)
    of a system (:mod:`rfggd_cli.control.cbf_clf_qp`): numbers or compiled expressions."""
    norms = []
    for i, (inputs, radius) in enumerate(src.norm_bounds):
        key = f"{src.norm_bounds_key}.{i}.max"
        value = radius if not isinstance(radius, str) else value_of(key, radius, sym, col,
                                                                    compiled, consts)  # fmt: skip
        if value is not None:
            index = tuple(src.inputs.index(n) for n in inputs)
            norms.append(NormBoundRow(index, tuple(inputs), value))
    robust = []
    certs = [*(("cbf", b) for b in src.barriers), *(("clf", c) for c in src.clfs)]
    for row, (kind, cert) in enumerate(certs):
        if cert.sigma is None:
            continue
        key = f"{cert.key}.robust.sigma"
        sigma = cert.sigma if not isinstance(cert.sigma, str) else value_of(
            key, cert.sigma, sym, col, compiled, consts)  # fmt: skip
        if sigma is not None:
            robust.append(RobustRow(row, f"{kind}_{cert.name}", sigma))
    return tuple(norms), tuple(robust)


def degree_bound(expr: sympy.Expr, variables: Sequence[sympy.Symbol]) -> int | None:
    """An upper bound of the total degree of ``expr`` as a polynomial in ``variables``, read
    from the tree without expanding it (None when it is not a polynomial in them): a sum has the
    largest degree of its terms, a product the sum, ``p**k`` (k a natural number) k times p's."""
    if not expr.free_symbols & set(variables):
        return 0
    if expr in variables:
        return 1
    if isinstance(expr, sympy.Add | sympy.Mul):
        degrees = [degree_bound(a, variables) for a in expr.args]
        if any(dg is None for dg in degrees):
            return None
        return max(degrees) if isinstance(expr, sympy.Add) else sum(degrees)  # type: ignore[arg-type]
    if isinstance(expr, sympy.Pow) and expr.exp.is_Integer and expr.exp >= 0:
        base = degree_bound(expr.base, variables)
        return None if base is None else base * int(expr.exp)
    return None


def _not_quadratic(expr: sympy.Expr, inputs: Sequence[sympy.Symbol], zero: ZeroTest) -> str | None:
    """Why a cost is not a polynomial of degree at most 2 in the inputs (None if it is). The
    degree is bounded from the tree; only a bound above 2 is checked further, by asking whether
    every third derivative in u vanishes (``(u + 1)**3 - u**3`` is quadratic). Nothing is
    expanded, so ``((u + 1)**1000)**1000`` costs no more than its text."""
    bound = degree_bound(expr, inputs)
    if bound is None:
        return "must be a polynomial of degree at most 2 in the inputs"
    if bound <= 2:
        return None
    for triple in itertools.combinations_with_replacement(inputs, 3):
        if not zero(sympy.diff(expr, *triple)):
            degree = (
                "3 in the inputs" if bound == 3 else f"3 or more in the inputs (at most {bound})"
            )
            return f"has degree {degree}; a QP cost is at most quadratic in u"
    return None


NOT_FINITE_WITH_CONSTANTS = "is not a real number with the constants' values (e.g. 1/M with M = 0)"


def _number(expr: sympy.Expr, const_values: Mapping[sympy.Symbol, float]) -> float | None:
    """The value of an expression free of t and x with the constants' values: a float (±inf
    included), or None when it is not real (complex, NaN, undefined such as 1/0)."""
    value = sympy.sympify(expr).subs(dict(const_values))
    try:
        number = complex(value.evalf())
    except (TypeError, ValueError, ArithmeticError):
        return None
    if number.imag != 0 or np.isnan(number.real):
        return None
    return float(number.real)


__all__ = ["NOT_FINITE_WITH_CONSTANTS", "bounds", "conic_rows", "cost", "value_of"]

"""The expression whitelist: what parses into which sympy expression, and what is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from rfggd_cli.expressions import ExpressionError, parse_expression

x, v, t, M = sympy.symbols("x v t M", real=True)
NAMES = {"x": x, "v": v, "t": t, "M": M}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x - t", x - t),
        ("-(0.1 + 5*v + 0.25*v**2)/M", -(sympy.Float(0.1) + 5 * v + sympy.Float(0.25) * v**2) / M),
        ("+x", x),
        ("sin(x)*cos(t) + tan(v)", sympy.sin(x) * sympy.cos(t) + sympy.tan(v)),
        ("exp(x) + log(v) + sqrt(M) + tanh(t)",
         sympy.exp(x) + sympy.log(v) + sympy.sqrt(M) + sympy.tanh(t)),
        ("abs(x) + atan2(v, x)", sympy.Abs(x) + sympy.atan2(v, x)),
        ("pi*x", sympy.pi * x),
        ("x**2", x**2),
        (3, sympy.Integer(3)),
        (2.5, sympy.Float(2.5)),
    ],
)  # fmt: skip
def test_whitelisted_grammar_parses_to_the_expected_expression(text, expected):
    assert sympy.simplify(parse_expression(text, NAMES) - expected) == 0


def test_integer_powers_stay_exact_polynomials():
    expr = parse_expression("(x - 4)**2 + v**2 - 1", NAMES)
    assert sympy.Poly(expr, x, v).total_degree() == 2
    assert sympy.diff(expr, x, 2) == 2


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("__import__('os').system('true')", ["`__import__('os').system` is not allowed"]),
        ("__import__('os')", ["function `__import__` is not allowed"]),
        ("x.real", ["`x.real`", "attribute access"]),
        ("(lambda: 1)()", ["lambda"]),
        ("'abc'", ["`'abc'`", "only numbers"]),
        ("vv + 1", ["unknown name `vv`", "(did you mean `v`?)"]),
        ("sinn(x)", ["function `sinn` is not allowed", "(did you mean `sin`?)"]),
        ("x ^ 2", ["write powers as **"]),
        ("x // 2", ["//"]),
        ("x[0]", ["subscripts"]),
        ("x < 1", ["comparisons"]),
        ("x if v else t", ["conditional"]),
        ("x and v", ["and/or"]),
        ("sin(x, v)", ["needs 1 argument(s), got 2"]),
        ("atan2(x)", ["needs 2 argument(s), got 1"]),
        ("sin(x=1)", ["keyword arguments"]),
        ("sin", ["is a function"]),
        ("10**10**10", ["exponent beyond"]),
        ("1j", ["only numbers"]),
        ("True", ["only numbers"]),
        ("x +", ["not a valid expression"]),
        ("", ["is empty"]),
        ("(" * 400 + "x" + ")" * 400, ["nested parentheses"]),
        ("-" * 5000 + "x", ["nested too deeply"]),
        ("x" + " + x" * 5000, ["longer than"]),
        # not a finite real wherever defined: found by tests/test_config_fuzz.py
        ("x/0", ["not a finite real number", "division by zero"]),
        ("log(0) + x", ["division by zero"]),
        ("0/0", ["undefined value"]),
        ("atan2(0, 0)", ["undefined value"]),
        ("sqrt(-1)*x", ["imaginary number"]),
        ("(-1)**0.5", ["imaginary number"]),
        ("1e400*x", ["an infinite number"]),
        ("sin(1e400)", ["a function of an infinite number"]),
        ("10**1000", ["beyond the float range"]),
        ("1e308*1e308", ["beyond the float range"]),
        ("atan2(abs(0), log(0))", ["cannot be evaluated"]),
    ],
)
def test_refused_with_the_offending_token(text, words):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text, NAMES)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message, message


@pytest.mark.parametrize("text", ["1e308", "2**1000*x", "exp(1000)", "sqrt(x)", "log(x)", "1/x"])
def test_finite_where_defined_is_kept(text):
    """Large but representable numbers, and singularities that depend on the state, parse."""
    assert parse_expression(text, NAMES).free_symbols <= {x}


def test_nothing_is_evaluated():
    # a name that exists in Python but is not declared is refused, never looked up
    for name in ("open", "eval", "exit", "globals", "np", "os"):
        with pytest.raises(ExpressionError, match=f"unknown name `{name}`"):
            parse_expression(f"{name}", NAMES)
    with pytest.raises(ExpressionError):
        parse_expression(True, NAMES)


def test_parsed_expression_evaluates_as_written():
    expr = parse_expression("-(0.1 + 5*v + 0.25*v**2)/M + sqrt(abs(x))", NAMES)
    value = float(expr.subs({v: 20.0, M: 1650.0, x: -4.0}))
    assert math.isclose(value, -(0.1 + 5 * 20 + 0.25 * 400) / 1650 + 2.0, rel_tol=1e-15)
    assert np.isfinite(value)

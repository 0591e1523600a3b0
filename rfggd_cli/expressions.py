r"""Expressions in configs: text parsed against a whitelist into sympy, never evaluated as code.

An expression (``"-(f0 + f1*v + f2*v**2)/M"``) may contain

* numbers, the names the caller declares (states, inputs, constants, ``t``, …) and ``pi``;
* the operators ``+ - * / **`` and parentheses;
* the functions sin, cos, tan, exp, log, sqrt, abs, tanh and atan2(y, x), called with
  positional arguments.

Anything else (attribute access, subscripts, ``__import__``, lambda, comparisons, strings,
keyword arguments, unknown names) is an :class:`ExpressionError` naming the offending token,
with a did-you-mean hint for a misspelled name. The text is parsed with :mod:`ast` and the
tree is walked node by node into sympy objects, so nothing from a config is ever passed to
``eval``, ``sympify`` or ``exec``. Integer exponents are kept exact (``x**2`` stays a
polynomial); a numeric exponent above ``MAX_EXPONENT`` in magnitude is refused, so that
``10**10**10`` cannot make sympy compute a huge integer. An expression whose value is not a
finite real wherever it is defined (``1/0``, ``log(0)``, ``sqrt(-1)``, ``1e400``: sympy's
``zoo``, ``oo``, ``nan`` or ``I`` in it) or that holds a number beyond the float range
(``10**1000``) is refused too.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Mapping

import sympy

from rfggd_cli.errors import suggest

FUNCTIONS = {
    "sin": sympy.sin,
    "cos": sympy.cos,
    "tan": sympy.tan,
    "exp": sympy.exp,
    "log": sympy.log,
    "sqrt": sympy.sqrt,
    "abs": sympy.Abs,
    "tanh": sympy.tanh,
    "atan2": sympy.atan2,
}
ARITY = {name: 2 if name == "atan2" else 1 for name in FUNCTIONS}
NAMED_CONSTANTS = {"pi": sympy.pi}
RESERVED = frozenset({*FUNCTIONS, *NAMED_CONSTANTS})
MAX_LENGTH = 10_000  # characters of one expression
MAX_EXPONENT = 1_000  # largest |numeric exponent|
FLOAT_MAX = sys.float_info.max
NOT_FINITE_REAL = {
    sympy.zoo: "a division by zero, e.g. 1/0 or log(0)",
    sympy.nan: "an undefined value, e.g. 0/0",
    sympy.oo: "an infinite number, e.g. 1e400",
    -sympy.oo: "an infinite number, e.g. -1e400",
    sympy.I: "an imaginary number, e.g. sqrt(-1)",
}  # constants that make an expression not a finite real, and where they come from
_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
}
_OPERATOR_TEXT = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.BitXor: "^ (write powers as **)",
    ast.BitAnd: "&",
    ast.BitOr: "|",
    ast.LShift: "<<",
    ast.RShift: ">>",
}


class ExpressionError(ValueError):
    """An expression that is not allowed or not well formed; the message names the token."""


def _token(text: str, node: ast.AST) -> str:
    segment = ast.get_source_segment(text, node)
    return segment if segment else type(node).__name__


class _Builder:
    """Walks a parsed expression into sympy, refusing everything outside the whitelist."""

    def __init__(self, text: str, symbols: Mapping[str, sympy.Expr]) -> None:
        self.text, self.symbols = text, symbols

    def fail(self, node: ast.AST, why: str) -> ExpressionError:
        return ExpressionError(f"`{_token(self.text, node)}` {why}")

    def build(self, node: ast.AST) -> sympy.Expr:
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(node, "is not allowed: only numbers are literals here")
            return sympy.Integer(value) if isinstance(value, int) else sympy.Float(value)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            operand = self.build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp):
            return self.binary(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        kind = {
            ast.Attribute: "is not allowed: attribute access",
            ast.Subscript: "is not allowed: subscripts",
            ast.Lambda: "is not allowed: lambda",
            ast.Compare: "is not allowed: comparisons",
            ast.BoolOp: "is not allowed: and/or",
            ast.IfExp: "is not allowed: conditional expressions",
        }.get(type(node), "is not allowed in an expression")
        raise self.fail(node, kind)

    def name(self, node: ast.Name) -> sympy.Expr:
        if node.id in self.symbols:
            return self.symbols[node.id]
        if node.id in NAMED_CONSTANTS:
            return NAMED_CONSTANTS[node.id]
        if node.id in FUNCTIONS:
            raise self.fail(node, f"is a function: call it, e.g. {node.id}(x)")
        known = [*self.symbols, *NAMED_CONSTANTS, *FUNCTIONS]
        raise ExpressionError(f"unknown name `{node.id}`{suggest(node.id, known)}")

    def binary(self, node: ast.BinOp) -> sympy.Expr:
        if type(node.op) in _OPERATOR_TEXT:
            raise self.fail(node, f"uses the operator {_OPERATOR_TEXT[type(node.op)]}, not allowed")
        left, right = self.build(node.left), self.build(node.right)
        if isinstance(node.op, ast.Pow):
            if right.is_number and not (abs(complex(right)) <= MAX_EXPONENT):
                raise self.fail(node, f"has an exponent beyond ±{MAX_EXPONENT}")
            return left**right
        return _BINARY[type(node.op)](left, right)

    def call(self, node: ast.Call) -> sympy.Expr:
        func = node.func
        if not isinstance(func, ast.Name):
            raise self.fail(func, "is not allowed: only the whitelisted functions can be called")
        if func.id not in FUNCTIONS:
            allowed = ", ".join(FUNCTIONS)
            hint = suggest(func.id, FUNCTIONS)
            raise ExpressionError(f"function `{func.id}` is not allowed{hint} (allowed: {allowed})")
        if node.keywords:
            raise self.fail(node, "is not allowed: keyword arguments")
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise self.fail(node, "is not allowed: starred arguments")
        if len(node.args) != ARITY[func.id]:
            raise self.fail(node, f"needs {ARITY[func.id]} argument(s), got {len(node.args)}")
        return FUNCTIONS[func.id](*(self.build(arg) for arg in node.args))


def parse_expression(value: str | float | int, symbols: Mapping[str, sympy.Expr]) -> sympy.Expr:
    """The sympy expression of a config value: a number, or text in the whitelisted grammar.

    symbols: the names the expression may use (e.g. states, inputs, constants and ``t``).
    Raises ExpressionError (its message names the offending token).
    """
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number or an expression, got boolean {value}")
    if isinstance(value, int | float):
        return sympy.Integer(value) if isinstance(value, int) else sympy.Float(value)
    if not isinstance(value, str):
        raise ExpressionError(f"expected a number or an expression, got {type(value).__name__}")
    if len(value) > MAX_LENGTH:
        raise ExpressionError(f"is longer than {MAX_LENGTH} characters")
    if not value.strip():
        raise ExpressionError("is empty")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise ExpressionError(f"is not a valid expression{where}: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError("cannot be parsed (nested too deeply?)") from None
    try:
        expression = _Builder(value.strip(), symbols).build(tree.body)
    except RecursionError:
        raise ExpressionError("is nested too deeply") from None
    except ExpressionError:
        raise
    except (TypeError, ValueError, ArithmeticError) as exc:  # sympy evaluating e.g. atan2(0, nan)
        raise ExpressionError(f"cannot be evaluated: {exc}") from None
    return _finite_real(expression)


def _finite_real(expression: sympy.Expr) -> sympy.Expr:
    """``expression``, or ExpressionError when it contains a non-finite or non-real constant,
    or a number beyond the float range (``10**1000``, which sympy keeps exact)."""
    for constant, origin in NOT_FINITE_REAL.items():
        if expression.has(constant):
            raise ExpressionError(f"is not a finite real number: it contains {origin}")
    if expression.has(sympy.AccumBounds):
        raise ExpressionError(
            "is not a finite real number: it contains a function of an infinite number, e.g. "
            "sin(1e400)"
        )
    for number in expression.atoms(sympy.Number):
        if abs(number) > FLOAT_MAX:
            raise ExpressionError(
                f"contains a number beyond the float range (|x| <= {FLOAT_MAX:.4g})"
            )
    return expression


def is_identifier(name: str) -> bool:
    """A name a system may declare: a Python identifier that is not reserved."""
    return name.isidentifier() and not name.startswith("_") and name not in RESERVED


__all__ = [
    "FUNCTIONS",
    "RESERVED",
    "ExpressionError",
    "is_identifier",
    "parse_expression",
]

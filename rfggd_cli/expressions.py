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
``10**10**10`` cannot make sympy compute a huge integer.

Budgets keep the symbolic work small whatever the text (each refusal says which one):

* a number beyond the float range (``10**1000``, ``(2**1000)**1000``) is refused at the
  operation that makes it, before sympy computes it (an exact integer of more than
  ``MAX_BITS`` bits is never built);
* nested powers multiply out (``(u**1000)**1000`` is ``u**1000000``): a combined exponent
  beyond ``MAX_EXPONENT`` is refused too;
* at most ``MAX_DEPTH`` levels of nesting (``sin(sin(…))``; a long sum or product is one level);
* a constant part that is not real (``(-1)**(1/3)``, sympy's complex principal root) is refused
  where it appears, so no imaginary part is ever dropped.

An expression whose value is not a finite real wherever it is defined (``1/0``, ``log(0)``,
``sqrt(-1)``, ``1e400``: sympy's ``zoo``, ``oo``, ``nan`` or ``I`` in it) is refused too.

Declared names (:func:`name_problem`) must be Python identifiers in Unicode NFKC form: Python
reads ``ｐｉ`` as ``pi`` and ``µ`` (micro sign) as ``μ`` (Greek mu), in expressions and in the
compiled code alike, so a name written otherwise would silently become another one.
"""

from __future__ import annotations

import ast
import math
import sys
import unicodedata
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
MAX_EXPONENT = 1_000  # largest |numeric exponent|, nested powers multiplied out
MAX_DEPTH = 40  # levels of nesting of an expression (a sum or a product is one level)
MAX_BITS = 1_100  # bits of an exact integer (numerator, denominator): beyond a float's range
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
_FAMILY = {ast.Add: "+", ast.Sub: "+", ast.Mult: "*", ast.Div: "*"}  # chains walked iteratively
_BEYOND_FLOAT = f"contains a number beyond the float range (|x| <= {FLOAT_MAX:.4g})"
NOT_REAL = (sympy.zoo, sympy.nan, sympy.oo, sympy.I)  # reported by _finite_real with their origin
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

    def beyond_float(self, node: ast.AST) -> ExpressionError:
        return ExpressionError(f"{_BEYOND_FLOAT}: `{_token(self.text, node)}`")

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
        if isinstance(node.op, ast.Pow):
            return self.power(node)
        # a chain ``a + b - c + …`` (or ``a * b / c …``) is walked down its left spine without
        # recursion, so that a long sum is one level however many terms it has
        chain = [node]
        family = _FAMILY[type(node.op)]
        while (
            isinstance(chain[-1].left, ast.BinOp) and _FAMILY.get(type(chain[-1].left.op)) == family
        ):
            chain.append(chain[-1].left)
        value = self.build(chain[-1].left)
        for link in reversed(chain):
            value = self.checked(link, _BINARY[type(link.op)](value, self.build(link.right)))
        return value

    def power(self, node: ast.BinOp) -> sympy.Expr:
        """``left**right`` within the budgets: numeric exponent, exact-number size, combined
        exponents of nested powers (module docstring)."""
        left, right = self.build(node.left), self.build(node.right)
        if right.is_number and not (abs(complex(right)) <= MAX_EXPONENT):
            raise self.fail(node, f"has an exponent beyond ±{MAX_EXPONENT}")
        if isinstance(left, sympy.Rational) and isinstance(right, sympy.Rational):
            bits = math.log2(max(abs(left.p), left.q)) * abs(right.p) / right.q
            if bits > MAX_BITS:
                raise self.beyond_float(node)
        result = left**right
        for part in (result, *(result.args if isinstance(result, sympy.Mul) else ())):
            combined = isinstance(part, sympy.Pow) and part.exp.is_number
            if combined and not abs(complex(part.exp)) <= MAX_EXPONENT:
                raise self.fail(
                    node,
                    f"has an exponent beyond ±{MAX_EXPONENT} once nested powers are "
                    f"multiplied out (it is {sympy.sstr(part.exp)})",
                )
        return self.checked(node, result)

    def checked(self, node: ast.AST, value: sympy.Expr) -> sympy.Expr:
        """``value`` of ``node``, refused when it is a number beyond the float range or a
        constant that is not real (the complex principal root ``(-1)**(1/3)``, say)."""
        if isinstance(value, sympy.Rational):
            if max(value.p.bit_length(), value.q.bit_length()) > MAX_BITS:
                raise self.beyond_float(node)
        elif isinstance(value, sympy.Float):
            if not abs(value) <= FLOAT_MAX:
                raise self.beyond_float(node)
        elif value.is_number and value.is_extended_real is False and not value.has(*NOT_REAL):
            shown = complex(value.evalf(6))
            hint = " (for a real odd root write -(8**(1/3)), not (-8)**(1/3))"
            raise self.fail(
                node,
                f"is not a real number: it is {shown.real:.6g}{shown.imag:+.6g}i{hint}",
            )
        return value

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
        return self.checked(node, FUNCTIONS[func.id](*(self.build(arg) for arg in node.args)))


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
        raise ExpressionError(f"is nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ExpressionError:
        raise
    except (TypeError, ValueError, ArithmeticError) as exc:  # sympy evaluating e.g. atan2(0, nan)
        raise ExpressionError(f"cannot be evaluated: {exc}") from None
    levels = depth(expression)
    if levels > MAX_DEPTH:
        raise ExpressionError(f"is nested too deeply: {levels} levels (at most {MAX_DEPTH})")
    return _finite_real(expression)


def depth(expression: sympy.Basic) -> int:
    """Levels of nesting of a sympy tree (a symbol or number is 1), counted without recursion."""
    deepest, stack = 0, [(expression, 1)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((arg, level + 1) for arg in node.args)
    return deepest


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
    """A name a system may declare: a Python identifier in NFKC form that is not reserved."""
    return name_problem(name) is None


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot be declared (None when it can): not an identifier, private
    (``_x``), reserved (``pi``, a function), ``t``, or not in Unicode NFKC form, the form Python
    reads names in (``ｐｉ`` is read as ``pi``, ``µ`` as ``μ``)."""
    if not name.isidentifier() or name.startswith("_"):
        return "is not a usable name (letters, digits and _, not starting with _)"
    normal = unicodedata.normalize("NFKC", name)
    if normal != name:
        if normal in RESERVED or normal == "t":
            return f"is read as {normal!r} by Python (Unicode NFKC), which is reserved"
        return f"is read as {normal!r} by Python (Unicode NFKC): write {normal!r}"
    if name in RESERVED or name == "t":
        return "is not a usable name: t, pi and the function names are reserved"
    return None


__all__ = [
    "FUNCTIONS",
    "RESERVED",
    "ExpressionError",
    "depth",
    "is_identifier",
    "name_problem",
    "parse_expression",
]

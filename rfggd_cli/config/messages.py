"""Pydantic validation errors as the project's one-line messages, ``dotted.key.path: message``.

Used for the experiment model and, with a key prefix, for a scenario's block model, so that a
problem is always named by the path the user wrote (``car.x00: unknown key (did you mean
`x0`?)``).
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Union

from pydantic import BaseModel, ValidationError

from rfggd_cli.errors import suggest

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


def kind(value: Any) -> str:
    """The YAML kind of a value: number, string, mapping, …"""
    return _KINDS.get(type(value), type(value).__name__)


def describe(value: Any) -> str:
    """A short description of a user value: ``string 'abc'``, ``number nan``, ``null``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{kind(value)} {text}"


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
        found = tp.model_fields.get(key) if isinstance(key, str) else None
        return found.annotation if found is not None else None
    args = typing.get_args(tp)
    origin = typing.get_origin(tp)
    if origin is dict and len(args) == 2:
        return args[1]
    if origin in (list, tuple) and args:
        return args[0]
    return None


def known_keys(root: type[BaseModel], loc: Sequence[Any]) -> list[str]:
    """Field names of the config model at ``loc`` below ``root`` (for did-you-mean hints)."""
    tp: Any = root
    for key in loc:
        tp = _child_type(tp, key)
        if tp is None:
            return []
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return []


def _message(root: type[BaseModel], error: Mapping[str, Any]) -> str:
    """One pydantic error as a message in the project's style."""
    code, msg, ctx = error["type"], error["msg"], error.get("ctx") or {}
    value = error.get("input")
    if code == "extra_forbidden":
        loc = error["loc"]
        return "unknown key" + suggest(str(loc[-1]), known_keys(root, loc[:-1]))
    if code == "missing":
        return "required key missing"
    if code in ("value_error", "assertion_error"):
        return msg.split(", ", 1)[1] if ", " in msg else msg
    if code == "finite_number":
        return f"must be a finite number, got {describe(value)}"
    if code in _BOUNDS:
        bound = next(iter(ctx.values()), "?")
        shown = f"{bound:g}" if isinstance(bound, float) else str(bound)
        return f"must be {_BOUNDS[code]} {shown}, got {describe(value)}"
    if code == "literal_error":
        return f"expected {ctx.get('expected', '?')}, got {describe(value)}"
    if code == "too_short" and "min_length" in ctx:
        return f"expected at least {ctx['min_length']} item(s), got {ctx.get('actual_length')}"
    if code == "too_long" and "max_length" in ctx:
        return f"expected at most {ctx['max_length']} item(s), got {ctx.get('actual_length')}"
    return f"{_EXPECTED.get(code, msg)}, got {describe(value)}"


def key_text(key: Any) -> str:
    """A key of the user's YAML as it appears in a ``key.path``: as written when it is plain
    printable text, else quoted with escapes (``'\\n'``), so that every problem stays on one
    line and names the key exactly."""
    text = str(key)
    if text and text.isprintable() and text.strip() == text:
        return text
    return repr(text)


def validation_problems(
    exc: ValidationError, *, root: type[BaseModel], prefix: str = ""
) -> list[str]:
    """A pydantic ValidationError as ``dotted.key.path: message`` lines.

    root: the model that was validated (for did-you-mean hints; the experiment's:
    :func:`rfggd_cli.config.models.problems_of`); prefix: the key path of that model in the YAML
    (``car`` for a scenario block).
    """
    lines: list[str] = []
    for error in exc.errors(include_url=False):
        loc = [key for key in error["loc"] if key != "[key]"]
        message = _message(root, error)
        if error["type"] == "missing" and loc and isinstance(loc[-1], int):
            loc, message = loc[:-1], f"too few items, got {describe(error.get('input'))}"
        path = ".".join(key_text(key) for key in [*([prefix] if prefix else []), *loc])
        line = f"{path or '<top level>'}: {message}"
        if line not in lines:
            lines.append(line)
    return lines


__all__ = ["describe", "key_text", "kind", "known_keys", "validation_problems"]

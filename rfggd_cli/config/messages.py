"""Pydantic validation errors as the project's one-line messages, ``dotted.key.path: message``.

Used for the experiment model and, with a key prefix, for a scenario's block model, so that a
problem is always named by the path the user wrote (``car.x00: unknown key (did you mean
`x0`?)``).
"""

from __future__ import annotations

import re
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


def _union_members(tp: Any) -> list[Any] | None:
    """The members of a union type (Optional's None aside), or None if ``tp`` is not one."""
    tp = _unwrap(tp)
    if typing.get_origin(tp) in (Union, types.UnionType):
        return [a for a in typing.get_args(tp) if a is not type(None)]
    return None


def _member(members: Sequence[Any], tag: str) -> Any:
    """The member of a union that pydantic's ``tag`` (``float``, ``constrained-str``,
    ``list[constrained-str]``, a model's class name) names, or None when none matches."""
    for member in members:
        inner = _unwrap(member)
        origin = typing.get_origin(inner)
        if isinstance(inner, type) and issubclass(inner, BaseModel) and tag == inner.__name__:
            return member
        if origin in (list, tuple, dict) and tag.startswith(f"{origin.__name__}["):
            return member
        if isinstance(inner, type) and tag.split("-")[-1] == inner.__name__:
            return member
    return None


def _user_path(root: type[BaseModel], loc: Sequence[Any]) -> tuple[list[Any], int | None]:
    """The key path the user wrote (pydantic's union tags such as ``float`` or
    ``list[constrained-str]`` removed), and how many keys deep the first union tag was (None
    without one), found by walking the models' types along ``loc``."""
    path: list[Any] = []
    union_at: int | None = None
    tp: Any = root
    for key in loc:
        members = _union_members(tp) if tp is not None else None
        if members is not None and isinstance(key, str) and len(members) > 1:
            union_at = len(path) if union_at is None else union_at
            tp = _member(members, key)
            continue
        path.append(key)
        tp = _child_type(tp, key) if tp is not None else None
    return path, union_at


_EXPECTED_GOT = re.compile(r"^expected (.+), got (.+)$")


def _one_per_union(errors: list[tuple[list[Any], int | None, str]]) -> list[tuple[list[Any], str]]:
    """One problem per value that failed every member of a union: the branch that got deepest
    (the user evidently meant it: ``rate: [5]`` is a list with a bad item, not a bad string),
    and where branches fail at the same key, their expectations joined (``expected a string or
    a list, got integer 5``)."""
    groups: dict[tuple[Any, ...], list[tuple[list[Any], str]]] = {}
    out: list[tuple[list[Any], str]] = []
    for path, union_at, message in errors:
        if union_at is None:
            out.append((path, message))
        else:
            groups.setdefault(tuple(path[:union_at]), []).append((path, message))
    for branch in groups.values():
        deepest = max(len(path) for path, _ in branch)
        kept = [(path, message) for path, message in branch if len(path) == deepest]
        matches = [_EXPECTED_GOT.match(message) for _, message in kept]
        if len(kept) > 1 and all(matches) and len({m.group(2) for m in matches if m}) == 1:
            wanted = list(dict.fromkeys(m.group(1) for m in matches if m))
            if "a number" in wanted and "an integer" in wanted:  # an integer is a number
                wanted.remove("an integer")
            got = matches[0].group(2) if matches[0] else ""
            kept = [(kept[0][0], f"expected {' or '.join(wanted)}, got {got}")]
        out.extend(kept)
    return out


def validation_problems(
    exc: ValidationError, *, root: type[BaseModel], prefix: str = ""
) -> list[str]:
    """A pydantic ValidationError as ``dotted.key.path: message`` lines.

    root: the model that was validated (for did-you-mean hints and for telling the user's keys
    from pydantic's union tags; the experiment's: :func:`rfggd_cli.config.models.problems_of`);
    prefix: the key path of that model in the YAML (``car`` for a scenario block).
    """
    errors: list[tuple[list[Any], int | None, str]] = []
    for error in exc.errors(include_url=False):
        raw = [key for key in error["loc"] if key != "[key]"]
        message = _message(root, error)
        path, union_at = _user_path(root, raw)
        if error["type"] == "missing" and path and isinstance(path[-1], int):
            path, message = path[:-1], f"too few items, got {describe(error.get('input'))}"
        errors.append((path, union_at, message))
    lines: list[str] = []
    for path, message in _one_per_union(errors):
        dotted = ".".join(key_text(key) for key in [*([prefix] if prefix else []), *path])
        line = f"{dotted or '<top level>'}: {message}"
        if line not in lines:
            lines.append(line)
    return lines


__all__ = ["describe", "key_text", "kind", "known_keys", "validation_problems"]

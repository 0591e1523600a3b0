"""Where scenarios come from: built-in modules, installed plugins, and ``module:NAME`` references.

A scenario is found by the name a config gives under ``scenario:``, in this order:

1. scenarios registered in this process (:func:`register_scenario`);
2. a built-in module ``rfggd_cli/scenarios/<name>.py`` that defines ``SCENARIO`` (adding a
   file there adds a scenario; nothing else lists them);
3. an entry point of the group ``rfggd.scenarios`` (an installed package adds a scenario with
   ``[project.entry-points."rfggd.scenarios"] my_robot = "my_pkg.robot:SCENARIO"``);
4. a reference ``package.module:NAME`` to a ScenarioSpec in a module of the config file's
   directory, else of the current directory, else importable from ``PYTHONPATH`` or an installed
   package, searched in that order (:func:`reference_dirs` says where the config file is; the
   CLI does, so a config names its module the same from wherever it runs). The module is
   imported, i.e. its code runs, as with any plugin; the YAML file itself is never evaluated.
   A module found in none of them is ``scenario: cannot import 'mod' (searched: DIR, DIR, then
   the Python path)``; a module that fails while importing (one of its own imports included)
   is ``scenario: importing 'mod' failed: TYPE: MESSAGE``.

The spec's ``name`` is the key of its block in the YAML (for a reference, too). Scenario modules
are found by importing them by name (:mod:`importlib`), so this module, which the config schema
uses, imports none of them until a config names one.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.metadata
import pkgutil
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from functools import cache
from pathlib import Path

from rfggd_cli.config.spec import ScenarioSpec
from rfggd_cli.errors import ConfigError

ENTRY_POINT_GROUP = "rfggd.scenarios"
_REFERENCE = re.compile(r"^[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*:[A-Za-z_]\w*$")
_PACKAGE = "rfggd_cli.scenarios"

_REGISTERED: dict[str, ScenarioSpec] = {}
# directories searched first for a module reference: the config file's (reference_dirs)
_REFERENCE_DIRS: ContextVar[tuple[Path, ...]] = ContextVar("reference_dirs", default=())


@contextmanager
def reference_dirs(*dirs: str | Path) -> Iterator[None]:
    """Within the block, a ``module:NAME`` reference is searched in ``dirs`` first (a config
    file's directory), then in the current directory, then on the Python path."""
    token = _REFERENCE_DIRS.set(tuple(Path(d).resolve() for d in dirs))
    try:
        yield
    finally:
        _REFERENCE_DIRS.reset(token)


def search_dirs() -> list[Path]:
    """Where a module reference is looked for before the Python path, in order."""
    return list(dict.fromkeys([*_REFERENCE_DIRS.get(), Path.cwd()]))


def register_scenario(spec: ScenarioSpec, *, replace: bool = False) -> ScenarioSpec:
    """Register ``spec`` under its name for this process (returns it, so it can decorate).

    Raises ValueError if a different scenario of that name is registered and not ``replace``.
    """
    if not isinstance(spec, ScenarioSpec):
        raise TypeError(f"expected a ScenarioSpec, got {type(spec).__name__}")
    old = _REGISTERED.get(spec.name)
    if old is not None and old is not spec and not replace:
        raise ValueError(f"scenario {spec.name!r} is already registered; pass replace=True")
    _REGISTERED[spec.name] = spec
    return spec


def unregister_scenario(name: str) -> None:
    """Forget a scenario registered with :func:`register_scenario` (no-op if absent)."""
    _REGISTERED.pop(name, None)


@cache
def _module_names() -> tuple[str, ...]:
    """Names of the modules of the scenarios package (none imported)."""
    package = importlib.import_module(_PACKAGE)
    return tuple(
        info.name
        for info in pkgutil.iter_modules(package.__path__)
        if not info.name.startswith("_") and not info.ispkg
    )


@cache
def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenario modules (those defining ``SCENARIO``), sorted."""
    names = []
    for name in _module_names():
        module = importlib.import_module(f"{_PACKAGE}.{name}")
        if isinstance(getattr(module, "SCENARIO", None), ScenarioSpec):
            names.append(name)
    return tuple(sorted(names))


def is_builtin(spec: ScenarioSpec) -> bool:
    """Whether ``spec`` is the ``SCENARIO`` of one of rfggd's own scenario modules."""
    return spec.name in builtin_names() and find_scenario(spec.name) is spec


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def scenario_names() -> list[str]:
    """Every scenario name a config can use without a ``module:NAME`` reference."""
    names = list(builtin_names())
    names += [n for n in _entry_points() if n not in names]
    names += [n for n in _REGISTERED if n not in names]
    return names


def _checked(spec: object, where: str) -> ScenarioSpec:
    if not isinstance(spec, ScenarioSpec):
        raise ConfigError(f"scenario: {where} is {type(spec).__name__}, expected a ScenarioSpec")
    return spec


def _import_top(top: str, dirs: list[Path]) -> None:
    """Import the top-level module ``top`` of a reference from the first of ``dirs`` that has
    it (that directory first on the path while it imports, so that its own imports of modules
    beside it work; then last, for the imports it makes later); nothing if none has it."""
    if top in sys.modules:
        return
    importlib.invalidate_caches()  # a module written since the directory was last listed
    found = next((d for d in dirs if importlib.machinery.PathFinder.find_spec(top, [str(d)])), None)
    if found is None:
        return
    where = str(found)
    sys.path.insert(0, where)
    try:
        importlib.import_module(top)
    finally:
        sys.path.remove(where)
        if where not in sys.path:
            sys.path.append(where)


def _load_reference(reference: str) -> ScenarioSpec:
    module_name, _, attr = reference.partition(":")
    dirs = search_dirs()
    try:
        _import_top(module_name.partition(".")[0], dirs)
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        parts = module_name.split(".")
        if exc.name in {".".join(parts[: i + 1]) for i in range(len(parts))}:
            searched = ", ".join(str(d) for d in dirs)
            raise ConfigError(
                f"scenario: cannot import {module_name!r} (searched: {searched}, then the "
                "Python path)"
            ) from None
        raise ConfigError(  # the module was found; an import of its own failed
            f"scenario: importing {module_name!r} failed: ModuleNotFoundError: {exc}"
        ) from None
    except Exception as exc:  # the user's module failed while importing
        raise ConfigError(
            f"scenario: importing {module_name!r} failed: {type(exc).__name__}: {exc}"
        ) from None
    if not hasattr(module, attr):
        raise ConfigError(f"scenario: module {module_name!r} has no {attr!r}")
    return _checked(getattr(module, attr), f"{reference!r}")


def find_scenario(name: str) -> ScenarioSpec | None:
    """The scenario a config names (see the module docstring), or None for an unknown name.

    Raises ConfigError for a ``module:NAME`` reference or an entry point that cannot be loaded.
    """
    if name in _REGISTERED:
        return _REGISTERED[name]
    if ":" in name:
        if not _REFERENCE.match(name):
            raise ConfigError(
                f"scenario: {name!r} is not a reference of the form package.module:NAME"
            )
        return _load_reference(name)
    if name in _module_names():  # import only the module of that name, not every scenario's
        spec = getattr(importlib.import_module(f"{_PACKAGE}.{name}"), "SCENARIO", None)
        if isinstance(spec, ScenarioSpec):
            return spec
    entry = _entry_points().get(name)
    if entry is None:
        return None
    try:
        loaded = entry.load()
    except Exception as exc:  # a broken plugin
        raise ConfigError(
            f"scenario: the plugin {entry.value!r} ({ENTRY_POINT_GROUP}) failed to load: "
            f"{type(exc).__name__}: {exc}"
        ) from None
    return _checked(loaded, f"the plugin {entry.value!r}")


__all__ = [
    "ENTRY_POINT_GROUP",
    "builtin_names",
    "find_scenario",
    "is_builtin",
    "reference_dirs",
    "register_scenario",
    "scenario_names",
    "search_dirs",
    "unregister_scenario",
]

"""Reading a directory's artifacts back for its figures: CSV columns, flags, metrics.

Every figure is drawn from the CSV/JSON artifacts of a run, sweep or compare directory, so
``rfggd plot RUN_DIR`` can redraw any of them without recomputing anything. Missing or
unparsable cells are NaN (e.g. the inputs of the infeasible last step), never fatal; a missing
column a figure needs is a ConfigError naming the file and the column.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.errors import ConfigError
from rfggd_cli.rundir import CONFIG, METRICS

TTI = "time_to_infeasibility"
_HORIZON_FILE = re.compile(r"^trajectory_H(-?\d+)\.csv$")  # rundir.trajectory_at_horizon


def as_float(cell: str) -> float:
    """One CSV cell as a float; empty or unparsable cells are NaN."""
    try:
        return float(cell)
    except ValueError:
        return math.nan


def floats(cells: Sequence[str]) -> np.ndarray:
    """CSV cells as float64, shape (n,)."""
    return np.array([as_float(cell) for cell in cells], dtype=float)


def n_rows(table: Mapping[str, Sequence[str]]) -> int:
    """Number of data rows of a table read by :func:`read_csv`."""
    return len(next(iter(table.values()), []))


def csv_column(table: Mapping[str, Sequence[str]], name: str) -> np.ndarray:
    """A column as float64, shape (n,); all NaN when the column is absent."""
    if name in table:
        return floats(table[name])
    return np.full(n_rows(table), np.nan)


def flags(table: Mapping[str, Sequence[str]], name: str, *, default: bool) -> np.ndarray:
    """A ``true``/``false`` column as bool, shape (n,); ``default`` when absent."""
    if name in table:
        return np.array([cell.strip().lower() == "true" for cell in table[name]], dtype=bool)
    return np.full(n_rows(table), default, dtype=bool)


def require(table: Mapping[str, Sequence[str]], names: Sequence[str], path: Path) -> None:
    """Raise ConfigError naming the columns of ``names`` that ``table`` lacks."""
    missing = [name for name in names if name not in table]
    if missing:
        found = ", ".join(table) or "none"
        raise ConfigError(f"{path}: expected column(s) {', '.join(missing)}, got columns: {found}")


def read_config(run_dir: Path) -> dict[str, Any]:
    """The directory's config.yaml as data ({} if it cannot be read: figures draw without it)."""
    import yaml

    try:
        data = yaml.safe_load((Path(run_dir) / CONFIG).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def read_metrics(run_dir: Path) -> dict[str, Any]:
    """``metrics.json`` of a directory as a dict; empty when the file does not exist.

    Raises ConfigError (one line naming the file and the key) when it is not a JSON object, or a
    field the figures read is not of its type (:data:`METRIC_FIELDS`)."""
    path = run_dir / METRICS
    if not path.is_file():
        return {}
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(metrics, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(metrics).__name__}")
    check_metrics(metrics, path)
    return metrics


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _names(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _wholes(value: Any) -> bool:
    return isinstance(value, list) and all(map(_whole, value))


def _summaries(value: Any) -> bool:
    """Per-θ Monte Carlo summaries: ``{label: {"samples": n, ...}}``."""
    return isinstance(value, dict) and all(
        isinstance(s, dict) and _whole(s.get("samples")) for s in value.values()
    )


_WHOLE, _NAMES = ("a whole number", _whole), ("a list of names (strings)", _names)
# the fields of metrics.json that the figures and the table checks read, and what each must be
METRIC_FIELDS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "scenario": ("a string", lambda v: isinstance(v, str)),
    "kind": ("a string", lambda v: isinstance(v, str)),
    "dt": ("a number", _number),
    "max_steps": _WHOLE,
    "time_to_infeasibility": _WHOLE,
    "initial_time_to_infeasibility": _WHOLE,
    "constant_time_to_infeasibility": _WHOLE,
    "cells": _WHOLE,
    "candidates": _WHOLE,
    "starts": _WHOLE,
    "start": ("a whole number or null", lambda v: v is None or _whole(v)),
    "horizon": ("a whole number or null", lambda v: v is None or _whole(v)),
    "feasible": ("true or false", lambda v: isinstance(v, bool)),
    "param_names": _NAMES,
    "axes": _NAMES,
    "states": _NAMES,
    "signals": _NAMES,
    "inputs": _NAMES,
    "certificates": _NAMES,
    "grid_shape": ("a list of whole numbers", _wholes),
    "horizons": ("a list of whole numbers", _wholes),
    "info": ("an object", lambda v: isinstance(v, dict)),
    "robustness": ("an object of per-θ summaries with whole sample counts", _summaries),
}
_INFO_FIELDS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "name": ("a string", lambda v: v is None or isinstance(v, str)),
    "title": ("an object of symbols (strings)",
              lambda v: isinstance(v, dict) and all(isinstance(s, str) for s in v.values())),
}  # fmt: skip


def check_metrics(metrics: Mapping[str, Any], path: Path) -> None:
    """ConfigError naming ``path`` and the key of the first field of :data:`METRIC_FIELDS`
    (and of ``info``) that is not of its type, or a sweep's ``cells`` that its ``grid_shape``
    contradicts."""
    fields = [(key, metrics[key], rule) for key, rule in METRIC_FIELDS.items() if key in metrics]
    info = metrics.get("info")
    if isinstance(info, dict):
        fields += [(f"info.{k}", info[k], rule) for k, rule in _INFO_FIELDS.items() if k in info]
    for key, value, (expected, valid) in fields:
        if not valid(value):
            shown = json.dumps(value, ensure_ascii=False)
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise ConfigError(f"{path}: {key}: expected {expected}, got {shown}")
    shape, cells = metrics.get("grid_shape"), metrics.get("cells")
    if shape is not None and cells is not None and math.prod(shape) != cells:
        grid = " x ".join(map(str, shape))
        raise ConfigError(f"{path}: cells: {cells}, but grid_shape {grid} has {math.prod(shape)}")


def number(value: Any, default: float) -> float:
    """``value`` as a finite float, else ``default`` (metrics may hold null or strings)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return default
    return out if math.isfinite(out) else default


def fmt(value: Any) -> str:
    """A compact label for an axis or parameter value."""
    if isinstance(value, float | np.floating):
        return f"{float(value):.4g}"
    return str(value)


def horizon_files(run_dir: Path) -> list[tuple[int, Path]]:
    """``(h, trajectory_H<h>.csv)`` of a compare directory, by increasing h."""
    found = []
    for path in run_dir.iterdir():
        match = _HORIZON_FILE.match(path.name)
        if match and path.is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


__all__ = [
    "METRIC_FIELDS",
    "TTI",
    "as_float",
    "check_metrics",
    "csv_column",
    "flags",
    "floats",
    "fmt",
    "horizon_files",
    "n_rows",
    "number",
    "read_config",
    "read_metrics",
    "require",
]

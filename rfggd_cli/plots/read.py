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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.errors import ConfigError
from rfggd_cli.rundir import METRICS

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


def read_metrics(run_dir: Path) -> dict[str, Any]:
    """``metrics.json`` of a directory as a dict; empty when the file does not exist."""
    path = run_dir / METRICS
    if not path.is_file():
        return {}
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(metrics, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(metrics).__name__}")
    return metrics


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
    "TTI",
    "as_float",
    "csv_column",
    "flags",
    "floats",
    "fmt",
    "horizon_files",
    "n_rows",
    "number",
    "read_metrics",
    "require",
]

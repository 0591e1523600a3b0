"""Run directories and their artifacts, written atomically.

Every artifact is written to a temporary file in the destination directory (``.tmp-*``),
flushed, fsynced and renamed over the target with ``os.replace``, so a reader (or a resumed
sweep) never sees a half-written file.

Run-directory contract:

- ``config.yaml`` (the resolved config) is written first, then CSVs and figures;
- ``metrics.json`` is written **last** by the caller: its presence means the run finished;
- an interrupted run gets an ``INTERRUPTED`` marker (:func:`mark_interrupted`), so
  :func:`is_complete` is "``metrics.json`` present and no ``INTERRUPTED``".

CSV conventions: ``\\n`` line endings, a header row, floats as ``repr(float(x))`` (shortest
round-trip exact form, ``nan``/``inf``/``-inf`` for non-finite values), booleans as
``true``/``false``, missing values as the empty string.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.errors import ConfigError

__all__ = [
    "RUN_MARKERS",
    "default_output_dir",
    "format_cell",
    "format_float",
    "is_complete",
    "mark_interrupted",
    "prepare_output_dir",
    "read_csv",
    "record_artifact",
    "write_bytes_atomic",
    "write_csv_atomic",
    "write_json_atomic",
    "write_text_atomic",
]

RUN_MARKERS = ("config.yaml", "metrics.json", "heatmap.csv", "trajectory.csv", "chunks")
INTERRUPTED = "INTERRUPTED"
# Every file rfggd writes into a prepared run directory is recorded in its manifest, so that
# --overwrite removes exactly rfggd's files (a user's own mydata.csv or notes.png is kept),
# whatever figures a scenario draws. Directories written before the manifest existed (rfggd
# 0.1) are recognised by these names; new artifacts never need to be listed here.
MANIFEST = ".rfggd-artifacts"
_LEGACY_ARTIFACTS = (
    "trajectory*.csv",
    "iterations.csv",
    "compare.csv",
    "trajectory.png",
    "heatmap.png",
    "iterates.png",
    "tti_vs_iteration.png",
    "leader_follower.png",
    "compare_panels.png",
    "follow.gif",
    "compare_follow.gif",
)
_TMP_PREFIX = ".tmp-"
_FILE_MODE = 0o644


# --------------------------------------------------------------------------------------------
# Formatting
# --------------------------------------------------------------------------------------------


def format_float(x: float) -> str:
    """A float as CSV text: ``repr(float(x))`` (round-trip exact), ``nan``, ``inf``, ``-inf``."""
    return repr(float(x))


def format_cell(value: Any) -> str:
    """A CSV cell: bool -> ``true``/``false``, int -> digits, float -> :func:`format_float`,
    str unchanged, None -> empty. numpy scalars count as their Python type."""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return format_float(value)
    if isinstance(value, str):
        return value
    if value is None:
        return ""
    raise TypeError(
        f"expected a bool, int, float, str or None CSV cell, got {type(value).__name__} {value!r}"
    )


def _jsonable(obj: Any) -> Any:
    """Plain JSON data: non-finite floats -> None, numpy -> Python, tuples -> lists."""
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, Mapping):
        return {
            key if isinstance(key, str) else str(key): _jsonable(value)
            for key, value in obj.items()
        }
    if isinstance(obj, list | tuple):
        return [_jsonable(value) for value in obj]
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(dataclasses.asdict(obj))
    raise TypeError(f"cannot write {type(obj).__name__} {obj!r} as JSON")


# --------------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------------


def _fsync_dir(directory: Path) -> None:
    """Persist a rename (POSIX); silently skipped where directories cannot be opened."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same directory, fsync, rename).

    The directory must exist. On failure the temp file is removed and the target untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_TMP_PREFIX, suffix=f"-{path.name}")
    try:
        with os.fdopen(fd, "wb") as handle:
            if hasattr(os, "fchmod"):
                os.fchmod(handle.fileno(), _FILE_MODE)
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    record_artifact(path)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write UTF-8 text atomically (no newline translation)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | Path, obj: Any) -> None:
    """Write strict JSON atomically: indent 2, key order kept, NaN/inf as null, final newline."""
    text = json.dumps(
        _jsonable(obj), indent=2, sort_keys=False, allow_nan=False, ensure_ascii=False
    )
    write_text_atomic(path, text + "\n")


def write_csv_atomic(
    path: str | Path, columns: Sequence[str], rows: Iterable[Sequence[Any]]
) -> None:
    """Write a CSV atomically: the header, then each row through :func:`format_cell`.

    Raises ValueError if a row's length differs from the header's.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for number, row in enumerate(rows, start=1):
        cells = [format_cell(value) for value in row]
        if len(cells) != len(columns):
            raise ValueError(
                f"{path}: row {number} has {len(cells)} cells, expected "
                f"{len(columns)} ({', '.join(columns)})"
            )
        writer.writerow(cells)
    write_text_atomic(path, buffer.getvalue())


def read_csv(path: str | Path) -> dict[str, list[str]]:
    """A CSV as ``{column: [raw strings]}`` in header order (empty dict for an empty file).

    Raises ConfigError if the file is missing, has duplicate columns or ragged rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    if len(set(header)) != len(header):
        raise ConfigError(f"{path}: duplicate column names in the header")
    for number, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ConfigError(
                f"{path}: line {number} has {len(row)} fields, expected {len(header)}"
            )
    return {name: [row[i] for row in body] for i, name in enumerate(header)}


# --------------------------------------------------------------------------------------------
# Run directories
# --------------------------------------------------------------------------------------------


def record_artifact(path: str | Path) -> None:
    """Add ``path``'s name to the manifest of its directory, if that is a prepared run directory
    (one holding the manifest); called for every file rfggd writes."""
    path = Path(path)
    manifest = path.parent / MANIFEST
    if not manifest.is_file():
        return
    names = manifest.read_text(encoding="utf-8").splitlines()
    if path.name not in names:
        with manifest.open("a", encoding="utf-8") as handle:
            handle.write(path.name + "\n")


def _unrecord(path: Path, name: str) -> None:
    """Remove ``name`` from the manifest of run directory ``path`` (if it is listed)."""
    manifest = path / MANIFEST
    if not manifest.is_file():
        return
    names = manifest.read_text(encoding="utf-8").splitlines()
    if name in names:
        kept = "".join(f"{n}\n" for n in names if n != name)
        manifest.write_text(kept, encoding="utf-8")


def _recorded(path: Path) -> set[str]:
    """Names in the manifest of a run directory (empty without one)."""
    try:
        return set((path / MANIFEST).read_text(encoding="utf-8").splitlines())
    except OSError:
        return set()


def _is_artifact(entry: Path, recorded: set[str]) -> bool:
    """Files and directories rfggd writes into a run directory (and may remove)."""
    name = entry.name
    return (
        name in RUN_MARKERS
        or name in recorded
        or name == INTERRUPTED
        or name.startswith(_TMP_PREFIX)
        or any(entry.match(pattern) for pattern in _LEGACY_ARTIFACTS)
    )


def _remove_artifacts(path: Path) -> None:
    """Remove rfggd's artifacts from ``path``; unknown files and directories are kept."""
    recorded = _recorded(path)
    for entry in path.iterdir():
        if not _is_artifact(entry, recorded):
            continue
        if entry.is_symlink() or not entry.is_dir():
            entry.unlink()
        elif entry.name == "chunks" or entry.name in recorded:  # rfggd's chunk directories
            shutil.rmtree(entry)


def _check_writable(path: Path) -> None:
    """Raise ConfigError unless a file can be created in ``path``."""
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"{path}: cannot write here: permission denied")
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=f"{_TMP_PREFIX}probe-")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write here: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def prepare_output_dir(path: str | Path, *, overwrite: bool = False, resume: bool = False) -> Path:
    """Create (or reuse) an output directory and return it.

    An existing directory that holds a run (any of RUN_MARKERS, or INTERRUPTED) or any
    non-hidden file is
    refused unless ``overwrite`` (remove rfggd's artifacts: RUN_MARKERS, the files its manifest
    lists, ``INTERRUPTED``, ``chunks/``; other files are kept) or ``resume`` (keep everything,
    drop the ``INTERRUPTED`` marker). The prepared directory holds the (hidden) manifest, to
    which every file rfggd writes there is added. Raises ConfigError if the path is a file,
    cannot be created or is not writable.
    """
    path = Path(path)
    if overwrite and resume:
        raise ConfigError("--overwrite and --resume exclude each other: give one of them")
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write here: {exc.strerror or exc}") from None
    _check_writable(path)
    entries = [entry for entry in path.iterdir() if not entry.name.startswith(".")]
    if resume:
        (path / INTERRUPTED).unlink(missing_ok=True)
        _unrecord(path, INTERRUPTED)  # the resumed directory's manifest lists what it holds
    elif overwrite:
        _remove_artifacts(path)
        (path / MANIFEST).write_text("", encoding="utf-8")
    elif any(entry.name in (*RUN_MARKERS, INTERRUPTED) for entry in entries):
        raise ConfigError(
            f"{path}: already holds a run; pass --overwrite to replace it or "
            "--resume to continue it"
        )
    elif entries:
        raise ConfigError(
            f"{path}: is not empty; pass --overwrite to write the run into it "
            "(files rfggd did not write are kept)"
        )
    (path / MANIFEST).touch()
    return path


def mark_interrupted(path: str | Path, reason: str = "interrupted") -> None:
    """Write the ``INTERRUPTED`` marker (reason and UTC time) into a run directory."""
    stamp = datetime.now(timezone.utc).isoformat(timespec="seconds")
    write_text_atomic(Path(path) / INTERRUPTED, f"{reason}\n{stamp}\n")


def is_complete(path: str | Path) -> bool:
    """True if the run directory has ``metrics.json`` and no ``INTERRUPTED`` marker."""
    path = Path(path)
    return (path / "metrics.json").is_file() and not (path / INTERRUPTED).exists()


def default_output_dir(
    config_path: str | Path,
    command: str,
    root: str | Path = "runs",
    *,
    now: datetime | None = None,
) -> Path:
    """``<root>/<config stem>-<command>-<YYYYmmdd-HHMMSS>``, with ``-2``, ``-3``... appended
    if that already exists. The directory is not created."""
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{Path(config_path).stem}-{command}-{stamp}"
    candidate, number = base, 1
    while candidate.exists():
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate

r"""What the figures written by this process drew, as plain data, by output path, when asked.

Describing a figure copies every line, mesh and text it holds, which only tests read: so nothing
is recorded until :func:`record_figures` switches recording on (the test suite does, for the
whole session). Then the figure modules record every PNG and GIF they write here
(:func:`record`), and :func:`drawn` returns the record (module docstring of
:mod:`rfggd_cli.plots.describe`). This module imports no matplotlib, so a process that had its
figures drawn by a figure process (:mod:`rfggd_cli.figure_process`, forked from it: it records
when its parent does) can :func:`adopt_drawn` the child's records without importing it.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

MAX_DRAWN = 256  # figures whose drawn data is kept per process (see drawn())

_DRAWN: dict[str, tuple[tuple[int, int, int], dict[str, Any]]] = {}
_RECORDING = False  # whether figures are described and recorded (record_figures)


def record_figures(enabled: bool = True) -> None:
    """Switch the recording of what figures drew on (or off) for this process (and the
    processes forked from it later)."""
    global _RECORDING
    _RECORDING = enabled


def recording() -> bool:
    """Whether figures written now are described and recorded."""
    return _RECORDING


def _key(path: Path) -> str:
    return os.path.abspath(path)


def _signature(path: Path) -> tuple[int, int, int]:
    """What identifies the file's contents as written: inode, size, modification time (ns)."""
    stat = os.stat(path)
    return stat.st_ino, stat.st_size, stat.st_mtime_ns


DrawnRecords = dict[str, tuple[tuple[int, int, int], dict[str, Any]]]


def _keep(records: DrawnRecords) -> None:
    """Keep ``records`` as the newest (the oldest go beyond MAX_DRAWN)."""
    for key, entry in records.items():
        _DRAWN.pop(key, None)
        _DRAWN[key] = entry
    while len(_DRAWN) > MAX_DRAWN:
        _DRAWN.pop(next(iter(_DRAWN)))


def record(out: Path, description: dict[str, Any]) -> None:
    """Keep ``description`` as what ``out`` holds (the oldest record goes beyond MAX_DRAWN)."""
    _keep({_key(out): (_signature(out), description)})


def drawn_records(paths: Sequence[Path]) -> DrawnRecords:
    """This process's records of ``paths`` (those it has), to hand to another process that
    :func:`adopt_drawn` s them (:mod:`rfggd_cli.figure_process`)."""
    return {key: _DRAWN[key] for key in map(_key, paths) if key in _DRAWN}


def adopt_drawn(records: DrawnRecords) -> None:
    """Take over another process's records of the files it drew here (they describe the same
    files, so :func:`drawn` still checks that they were not replaced since)."""
    _keep(records)


def drawn(path: Path) -> dict[str, Any]:
    """What the figure last written to ``path`` by this process drew, as plain data.

    A PNG: ``{"kind": "png", "dpi", "size", "suptitle", "axes"}``; a GIF: ``{"kind": "gif",
    "dpi", "fps", "frames"}`` with one ``{"size", "suptitle", "axes"}`` per frame, in order.
    ``size`` is the figure size in inches and ``axes`` holds one
    :func:`~rfggd_cli.plots.describe.describe_axes` entry per axes of the figure (colour bars
    included). Raises KeyError when this process has not written ``path`` while recording
    (:func:`record_figures`), or the file was removed or replaced since. The record is a copy:
    changing it changes nothing.
    """
    key = _key(path)
    if key not in _DRAWN:
        raise KeyError(f"{path}: no figure drawn to this path in this process")
    signature, description = _DRAWN[key]
    try:
        current = _signature(Path(key))
    except OSError:
        current = None
    if current != signature:
        raise KeyError(f"{path}: removed or replaced since this process drew it")
    return copy.deepcopy(description)


__all__ = [
    "MAX_DRAWN",
    "DrawnRecords",
    "adopt_drawn",
    "drawn",
    "drawn_records",
    "record",
    "record_figures",
    "recording",
]

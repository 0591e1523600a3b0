"""Where a directory's results come from: ``metrics.json``'s ``provenance`` block.

Written by :func:`rfggd_cli.rundir.finish_directory` with every run, sweep and compare
directory, and shown by ``rfggd report``: the rfggd version, the command line (as the ``rfggd``
command received it; None when the job was called from Python), the start time (UTC, ISO 8601)
and the machine (host, platform, Python, CPU count). The seeds are the config's (``seed``,
``uncertainty.seed``), and the wall time is ``wall_seconds``.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import os
import platform
import shlex
import time
from collections.abc import Sequence
from typing import Any

_COMMAND: list[str] | None = None  # the arguments of the running rfggd command (record_command)


def record_command(args: Sequence[str] | None) -> None:
    """Remember the arguments the ``rfggd`` command was called with (after ``rfggd``); None
    when it has ended."""
    global _COMMAND
    _COMMAND = None if args is None else [str(arg) for arg in args]


def command_line() -> str | None:
    """``rfggd run configs/car.yaml --out x`` (shell-quoted), or None outside the command."""
    return None if _COMMAND is None else shlex.join(["rfggd", *_COMMAND])


def _version() -> str:
    try:
        return importlib.metadata.version("rfggd")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def provenance(start: float) -> dict[str, Any]:
    """The provenance block of a directory whose computation began at the
    ``time.perf_counter()`` value ``start``."""
    began = time.time() - (time.perf_counter() - start)
    return {
        "rfggd": _version(),
        "command": command_line(),
        "started": _dt.datetime.fromtimestamp(began, _dt.timezone.utc).isoformat(
            timespec="seconds"
        ),
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
    }


__all__ = ["command_line", "provenance", "record_command"]

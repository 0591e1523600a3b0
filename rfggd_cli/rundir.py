"""Closing a run, sweep or compare directory: its figures, then ``metrics.json`` last.

The presence of ``metrics.json`` means the directory is complete (:mod:`rfggd_cli.artifacts`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from rfggd_cli.artifacts import write_json_atomic


def finish_directory(out_dir: Path, metrics: dict[str, Any], start: float) -> list[Path]:
    """Close a run/sweep/compare directory: ``wall_seconds`` (computation and CSVs, up to now,
    from the ``time.perf_counter()`` value ``start``), the figures (by the command's figure
    process, if it has one: :mod:`rfggd_cli.figure_process`), then ``metrics.json``."""
    from rfggd_cli.figure_process import draw_figures

    metrics["wall_seconds"] = time.perf_counter() - start
    figures = draw_figures(out_dir, metrics)
    write_json_atomic(out_dir / "metrics.json", metrics)
    return [*figures, out_dir / "metrics.json"]

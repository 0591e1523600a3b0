"""``run_sweep(config) -> SweepResult``: a parameter grid as a time-to-infeasibility heatmap.

The grid's cells (:mod:`rfggd_cli.grid`: values, configs, batched closed loops, rows) are split
into chunks of ``sweep.chunk_size`` in grid order, kept by a
:class:`~rfggd_cli.chunks.ChunkStore` in ``chunks/``: each finished chunk is written at once
(atomically), and ``heatmap.csv`` is assembled from the chunks in grid order, so an in-process,
a local-cluster and a remote-cluster sweep, and a resumed one, give the same bytes. A sweep is
resumed (``--resume``) only into a directory holding a sweep of this very config and chunk size.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rfggd_cli.artifacts import write_text_atomic
from rfggd_cli.chunks import PLAN_FILE, ChunkStore, Rows, compute_chunks, digest, pieces
from rfggd_cli.cluster import require_cluster
from rfggd_cli.config import ExperimentConfig, config_to_dict, dump_config_yaml
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.errors import ConfigError
from rfggd_cli.figure_process import IN_PROCESS
from rfggd_cli.grid import chunk_task, evaluate_cells, heatmap_columns
from rfggd_cli.progress import SILENT, Progress
from rfggd_cli.rundir import (
    CHUNKS,
    CONFIG,
    HEATMAP,
    METRICS,
    NOT_A_SWEEP,
    FigureDrawer,
    finish_directory,
    metrics_header,
)
from rfggd_cli.scenarios import build_scenario

NO_SWEEP = "sweep: the config has no sweep block (add sweep.axes)"


@dataclass
class SweepResult:
    """A finished sweep: its metrics, the heatmap table and where it was written."""

    metrics: dict[str, Any]
    columns: list[str]
    rows: Rows
    out_dir: Path | None
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # chunks on disk computed again, and why

    def summary_lines(self) -> list[str]:
        m = self.metrics
        return [
            *self.notes,
            f"{m['cells']} cells ({' x '.join(map(str, m['grid_shape']))}), "
            f"{m['feasible_cells']} feasible for all {m['max_steps']} steps; "
            f"time to infeasibility {m['min_time_to_infeasibility']}..."
            f"{m['max_time_to_infeasibility']} steps",
            f"wall time: {m['wall_seconds']:.3f} s, of which computing the cells "
            f"{m['compute_seconds']:.3f} s ({m['computed_chunks']} chunks computed, "
            f"{m['resumed_chunks']} resumed)",
        ]

    def column(self, name: str) -> list[str]:
        i = self.columns.index(name)
        return [r[i] for r in self.rows]


def _plan(config: ExperimentConfig) -> dict[str, Any]:
    """What the chunks are of: the config (where it runs aside) and the chunking."""
    data = config_to_dict(config)
    data.get("sweep", {}).pop("scheduler", None)
    data.get("sweep", {}).pop("workers", None)
    assert config.sweep is not None
    return {
        "config_sha256": digest(data),
        "cells": config.sweep.n_cells(),
        "chunk_size": config.sweep.chunk_size,
    }


def _check_resumable(out_dir: Path) -> None:
    """A sweep is resumed only in a directory that holds nothing of a run or a comparison (and,
    without a sweep's chunk plan, no metrics.json or heatmap.csv either)."""
    planned = (out_dir / CHUNKS / PLAN_FILE).exists()
    others = [
        name
        for name in NOT_A_SWEEP
        if (out_dir / name).exists() and not (planned and name in (METRICS, HEATMAP))
    ]
    if others:
        why = "which a sweep never writes" if planned else "but no chunks/plan.json"
        raise ConfigError(
            f"{out_dir}: --resume: not a sweep directory (it holds {', '.join(others)} {why}); "
            "rerun with --overwrite or another --out"
        )


def _check_metrics(config: ExperimentConfig, scenario: Scenario) -> None:
    """ConfigError where ``sweep.metrics`` asks what the scenario cannot give."""
    asked = config.sweep.metrics if config.sweep is not None else None
    if scenario.reward is None and "reward_sum" in (asked or ()):
        raise ConfigError(
            f"sweep.metrics: reward_sum needs a reward, and scenario {config.scenario} has none"
        )
    if not scenario.controller.barriers and "time_to_unsafety" in (asked or ()):
        raise ConfigError(
            "sweep.metrics: time_to_unsafety needs a barrier (h < 0 is unsafe), and the "
            f"scenario {config.scenario} has none"
        )


def run_sweep(
    config: ExperimentConfig,
    *,
    out_dir: Path | None = None,
    progress: Progress = SILENT,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    figures: FigureDrawer = IN_PROCESS,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepResult:
    """Evaluate the grid; write chunk files, heatmap.csv, heatmap.png, metrics.json (last).
    ``on_chunk(i)`` is called as chunk i is saved. A config without a sweep block, or whose
    block was set aside (``check_sweep=False``), is refused with NO_SWEEP or its problems."""
    if config.sweep is None:
        raise ConfigError(config.sweep_problems or NO_SWEEP)
    require_cluster(scheduler, workers)
    start = time.perf_counter()
    scenario = build_scenario(config)
    _check_metrics(config, scenario)
    columns = heatmap_columns(config, scenario)
    out = None if out_dir is None else Path(out_dir)
    store = ChunkStore(
        None if out is None else out / CHUNKS, _plan(config), config.sweep.n_cells(),
        config.sweep.chunk_size, ",".join(columns) + "\n", work="sweep",
        mismatch="a sweep of a different config (or chunk size)",
    )  # fmt: skip
    if out is not None:
        if resume:
            _check_resumable(out)
        store.open(resume=resume)
        if resume:  # until the sweep ends, the directory is not complete
            (out / METRICS).unlink(missing_ok=True)
        write_text_atomic(out / CONFIG, dump_config_yaml(config))
    todo = store.todo
    data = config_to_dict(config) if (scheduler or workers) else None
    computing = time.perf_counter()
    with progress.task("sweep chunks", total=len(store.parts)) as bar:
        bar.advance(store.resumed)

        def finish(i: int, rows: Rows) -> None:
            store.save(i, rows)
            bar.advance()
            if on_chunk is not None:
                on_chunk(i)

        compute_chunks(
            todo,
            lambda i: evaluate_cells(config, store.parts[i], scenario),
            chunk_task,
            lambda i: (data, store.parts[i]),
            finish,
            scheduler=scheduler,
            workers=workers,
            split=lambda i, n: [(data, piece) for piece in pieces(store.parts[i], n)],
        )
    computed = time.perf_counter()
    rows = store.rows()
    result = SweepResult(_metrics(config, scenario, columns, rows), columns, rows, out,
                         notes=store.notes)  # fmt: skip
    result.metrics.update(
        computed_chunks=len(todo),
        resumed_chunks=store.resumed,
        chunk_size=config.sweep.chunk_size,
        chunks=len(store.parts),
        compute_seconds=computed - computing,
    )
    if out is not None:
        write_text_atomic(out / HEATMAP, store.table())
        result.files = [out / HEATMAP, *finish_directory(out, result.metrics, start, figures)]
    else:
        result.metrics["wall_seconds"] = time.perf_counter() - start
    return result


def _metrics(
    config: ExperimentConfig, scenario: Scenario, columns: list[str], rows: Rows
) -> dict[str, Any]:
    assert config.sweep is not None
    tti = [int(r[columns.index("time_to_infeasibility")]) for r in rows]
    feas = [r[columns.index("feasible")] == "true" for r in rows]
    statuses = [r[columns.index("status")] for r in rows]
    return {
        **metrics_header(config.scenario, config.dt, config.steps, kind="sweep"),
        "axes": list(config.sweep.axes),
        "grid_shape": list(config.sweep.grid_shape()),
        "cells": len(rows),
        "feasible_cells": int(sum(feas)),
        "min_time_to_infeasibility": min(tti),
        "max_time_to_infeasibility": max(tti),
        "status_counts": {s: statuses.count(s) for s in sorted(set(statuses))},
        "info": dict(scenario.info),
        "param_names": list(scenario.param_names),
    }


__all__ = ["NO_SWEEP", "SweepResult", "run_sweep"]

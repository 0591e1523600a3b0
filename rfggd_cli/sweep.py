"""Parameter-grid sweeps: time-to-infeasibility heatmaps, batched, chunked, resumable, on Dask.

Grid: the axes of ``sweep.axes`` in config order, last axis fastest. An axis is a parameter
(``a``) or a dotted config path (``car.x0``). Cells are split into chunks of ``sweep.chunk_size``
in grid order. Inside a chunk, cells that share the controller structure (same builder output
apart from θ and x₀) are rolled out as one batch; axes that change the structure (``car.c``,
``adaptation.horizon``, …) give separate batches. Each finished chunk is written at once to
``chunks/chunk-NNNNN.csv`` (atomically); ``heatmap.csv`` is assembled from the chunk files in grid
order, so an in-process, a local-cluster and a remote-cluster sweep, and a resumed one, give the
same bytes.

What a cell evaluates: the closed loop with the cell's θ held constant, or, when the config has
online adaptation (``adaptation.method: rfggd``, ``mode: online``, ``horizon > 0``), the adaptive
closed loop.
Offline RFGGD iterations are a run-level procedure and are not applied per cell: the heatmap shows
where an initial θ lands (paper Fig. 3).

Rows: the axis columns, ``time_to_infeasibility`` (steps; = steps when never infeasible),
``feasible``, ``reward_sum`` (scenarios with a reward; exactly rounded sum, ``math.fsum``) and
``status``: ``ok``, or the QP status at the first failing step (``infeasible``, ``unbounded``,
``failed`` for a numerical fault such as a NaN state or a solver failure after the Clarabel
fallback), so faults are recorded, never turned into zeros.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli import chunks
from rfggd_cli.artifacts import (
    format_cell,
    write_text_atomic,
)
from rfggd_cli.config import (
    ExperimentConfig,
    SweepConfig,
    axis_target,
    cell_config,
    config_to_dict,
    dump_config_yaml,
    parse_config,
)
from rfggd_cli.errors import ConfigError
from rfggd_cli.progress import progress_bar
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.rollout import rollout
from rfggd_cli.rundir import finish_directory
from rfggd_cli.scenarios import build_scenario

CHUNK_DIR = "chunks"


@dataclass
class SweepResult:
    """A finished sweep: its metrics, the heatmap table and where it was written."""

    metrics: dict[str, Any]
    columns: list[str]
    rows: list[list[str]]
    out_dir: Path | None
    files: list[Path] = field(default_factory=list)

    def summary_lines(self) -> list[str]:
        m = self.metrics
        return [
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


def grid(sweep: SweepConfig) -> tuple[list[str], list[list[float]]]:
    """Axis names and their points."""
    names = list(sweep.axes)
    return names, [sweep.axes[n].points() for n in names]


def cell_values(points: Sequence[Sequence[float]], index: int) -> tuple[float, ...]:
    """Axis values of cell ``index`` in grid order (last axis fastest)."""
    out = []
    for pts in reversed(points):
        index, r = divmod(index, len(pts))
        out.append(pts[r])
    return tuple(reversed(out))


def columns_for(config: ExperimentConfig) -> list[str]:
    names = list(config.sweep.axes) if config.sweep else []
    has_reward = build_scenario(config).reward is not None
    return [
        *names,
        "time_to_infeasibility",
        "feasible",
        *(["reward_sum"] if has_reward else []),
        "status",
    ]


# -- evaluating a chunk --------------------------------------------------------------------------


def evaluate_cells(config: ExperimentConfig, indices: Sequence[int]) -> list[list[str]]:
    """Formatted heatmap rows of the given cells (pure: the same cells give the same rows)."""
    assert config.sweep is not None
    names, points = grid(config.sweep)
    targets = [axis_target(config, n) for n in names]
    param_axes = [i for i, t in enumerate(targets) if t.startswith("controller.params.")]
    other_axes = [i for i in range(len(names)) if i not in param_axes]
    base = config_to_dict(config)
    int_axes = {i for i, t in enumerate(targets) if _is_int_field(base, t)}
    values = [
        tuple(int(v) if k in int_axes else v for k, v in enumerate(cell_values(points, i)))
        for i in indices
    ]
    base_cache: dict[tuple[float, ...], Any] = {}
    groups: dict[Any, list[int]] = {}
    cells = []
    for pos, vals in enumerate(values):
        key = tuple(vals[i] for i in other_axes)
        if key not in base_cache:
            cfg = cell_config(config, {names[i]: vals[i] for i in other_axes})
            base_cache[key] = (cfg, build_scenario(cfg))
        cfg, sc = base_cache[key]
        theta = sc.theta_from({targets[i].rsplit(".", 1)[1]: vals[i] for i in param_axes})
        cells.append((cfg, sc, theta))
        online = is_online(cfg)
        gkey = (
            (pos,)
            if online
            else (
                sc.controller,
                cfg.dt,
                cfg.steps,
                sc.t0,
                cfg.controller.backend,
                type(sc.reward),
                repr(sc.reward),
            )
        )
        groups.setdefault(gkey, []).append(pos)
    out: list[list[str] | None] = [None] * len(values)
    for members in groups.values():
        cfg, sc, _ = cells[members[0]]
        thetas = np.stack([cells[m][2] for m in members])
        x0s = np.stack([cells[m][1].x0 for m in members])
        if is_online(cfg):
            from rfggd_cli.experiment import adapt_settings
            from rfggd_cli.online import run_online

            sc_cell = cells[members[0]][1]
            res = run_online(
                sc_cell, cfg.steps, cfg.adaptation.horizon, adapt_settings(cfg), theta0=thetas[0]
            )
            summaries = [_summary(res.roll, 0, sc_cell.reward is not None)]
        else:
            roll = rollout(
                sc, thetas, cfg.steps, x0=x0s, backend=cfg.controller.backend, record=False
            )
            summaries = [_summary(roll, b, sc.reward is not None) for b in range(len(members))]
        for m, summ in zip(members, summaries, strict=True):
            out[m] = [format_cell(v) for v in (*values[m], *summ)]
    return [r for r in out if r is not None]


def is_online(config: ExperimentConfig) -> bool:
    """Whether a cell runs the adaptive closed loop (online RFGGD with a look-ahead H > 0)."""
    a = config.adaptation
    return a.uses_rfggd() and a.mode == "online" and a.horizon > 0


def _is_int_field(data: dict, dotted: str) -> bool:
    """Whether the config value at a dotted path is an integer (e.g. adaptation.horizon)."""
    node: Any = data
    for key in dotted.split("."):
        node = node[int(key)] if isinstance(node, list) else node.get(key)
    return isinstance(node, int) and not isinstance(node, bool)


def _summary(roll, b: int, has_reward: bool) -> tuple:
    tti = int(roll.time_to_infeasibility[b])
    feasible = tti >= roll.steps
    status = "ok" if feasible else QPStatus.label_of(roll.status[tti, b])
    reward = (math.fsum(roll.rewards[:tti, b].tolist()),) if has_reward else ()
    return (tti, feasible, *reward, status)


def _chunk_task(config_data: dict, indices: list[int]) -> list[list[str]]:
    """Dask task: rebuild the config from plain data (picklable) and evaluate the cells."""
    return evaluate_cells(parse_config(config_data), indices)


# -- chunk files, plan, resume -----------------------------------------------------------------


def _plan(config: ExperimentConfig) -> dict[str, Any]:
    data = config_to_dict(config)
    data.get("sweep", {}).pop("scheduler", None)
    data.get("sweep", {}).pop("workers", None)
    assert config.sweep is not None
    return {
        "config_sha256": chunks.digest(data),
        "cells": config.sweep.n_cells(),
        "chunk_size": config.sweep.chunk_size,
    }


def _check_resume(out_dir: Path, plan: dict[str, Any]) -> None:
    """A directory can be resumed if it holds a sweep of this very plan (or nothing of a run);
    its metrics.json, if any, is removed first: until the sweep ends it is not complete."""
    p = out_dir / CHUNK_DIR / chunks.PLAN_FILE
    if not p.exists():
        others = [
            n
            for n in (
                "trajectory.csv",
                "compare.csv",
                "horizons.csv",
                "metrics.json",
                "heatmap.csv",
            )
            if (out_dir / n).exists()
        ]
        if others:
            raise ConfigError(
                f"{out_dir}: --resume: not a sweep directory (it holds {', '.join(others)} but "
                "no chunks/plan.json); rerun with --overwrite or another --out"
            )
        return
    try:
        old = json.loads(p.read_text())
    except (OSError, ValueError):
        raise ConfigError(f"{p}: unreadable sweep plan; rerun with --overwrite") from None
    if old != plan:
        raise ConfigError(
            f"{out_dir}: --resume: this directory holds a sweep of a different config "
            "(or chunk size); rerun with --overwrite or another --out"
        )
    (out_dir / "metrics.json").unlink(missing_ok=True)


# -- the sweep -----------------------------------------------------------------------------------


def run_sweep(
    config: ExperimentConfig,
    *,
    out_dir: Path | None = None,
    progress: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepResult:
    """Evaluate the grid; write chunk files, heatmap.csv, heatmap.png, metrics.json (last)."""
    if config.sweep is None:
        raise ConfigError("sweep: the config has no sweep block (add sweep.axes)")
    start = time.perf_counter()
    sweep = config.sweep
    cs = sweep.chunk_size
    parts = chunks.split(sweep.n_cells(), cs)
    columns = columns_for(config)
    header = ",".join(columns) + "\n"
    plan = _plan(config)
    done: dict[int, list[list[str]]] = {}
    store = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        store = out_dir / CHUNK_DIR
        if resume:
            _check_resume(out_dir, plan)
        store.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out_dir / "config.yaml", dump_config_yaml(config))
        chunks.write_plan(store, plan)
        if resume:
            done = chunks.resumed_chunks(store, len(parts))
    resumed = len(done)
    todo = [i for i in range(len(parts)) if i not in done]

    def finish(i: int, rows: list[list[str]]) -> None:
        done[i] = rows
        chunks.save_chunk(store, i, header, rows)
        bar.advance()
        if on_chunk is not None:
            on_chunk(i)

    data = config_to_dict(config) if (scheduler or workers) else None
    computing = time.perf_counter()
    with progress_bar(progress, "sweep chunks", total=len(parts)) as bar:
        bar.advance(resumed)
        chunks.compute_chunks(
            todo,
            lambda i: evaluate_cells(config, parts[i]),
            _chunk_task,
            lambda i: (data, parts[i]),
            finish,
            scheduler=scheduler,
            workers=workers,
            split=lambda i, n: [(data, piece) for piece in chunks.pieces(parts[i], n)],
        )
    computed = time.perf_counter()
    rows = [r for i in range(len(parts)) for r in done[i]]
    result = SweepResult(_metrics(config, columns, rows), columns, rows, out_dir)
    result.metrics.update(
        computed_chunks=len(todo),
        resumed_chunks=resumed,
        chunk_size=cs,
        chunks=len(parts),
        compute_seconds=computed - computing,
    )
    if out_dir is not None:
        write_text_atomic(out_dir / "heatmap.csv", header + chunks.lines(rows))
        result.files = [out_dir / "heatmap.csv", *finish_directory(out_dir, result.metrics, start)]
    else:
        result.metrics["wall_seconds"] = time.perf_counter() - start
    return result


def _metrics(config: ExperimentConfig, columns: list[str], rows: list[list[str]]) -> dict:
    assert config.sweep is not None
    tti = [int(r[columns.index("time_to_infeasibility")]) for r in rows]
    feas = [r[columns.index("feasible")] == "true" for r in rows]
    statuses = [r[columns.index("status")] for r in rows]
    sc = build_scenario(config)
    return {
        "scenario": config.scenario,
        "kind": "sweep",
        "status": "complete",
        "dt": config.dt,
        "max_steps": config.steps,
        "axes": list(config.sweep.axes),
        "grid_shape": list(config.sweep.grid_shape()),
        "cells": len(rows),
        "feasible_cells": int(sum(feas)),
        "min_time_to_infeasibility": min(tti),
        "max_time_to_infeasibility": max(tti),
        "status_counts": {s: statuses.count(s) for s in sorted(set(statuses))},
        "info": dict(sc.info),
        "param_names": list(sc.param_names),
    }


def parameter_heatmap(
    config: ExperimentConfig, scenario, points: np.ndarray | None = None
) -> tuple[list[str], list[list[str]]]:
    """The time-to-infeasibility map over a two-parameter scenario's parameters (the background
    of the iterates figure): the config's sweep if its axes are exactly the parameters and cover
    ``points`` (n, 2) (the iterates), else a 60 × 60 log-spaced grid from 0.05 to the upper
    parameter bound (1/Δt for rates)."""
    names = list(scenario.param_names)
    data = config_to_dict(config)
    sweep = data.get("sweep")
    covers = bool(sweep) and list(sweep.get("axes", {})) == names
    if covers and points is not None and config.sweep is not None:
        for k, n in enumerate(names):
            pts = config.sweep.axes[n].points()
            covers &= bool(min(pts) <= points[:, k].min() and points[:, k].max() <= max(pts))
    if not covers:
        data["sweep"] = {
            "axes": {
                n: {"start": 0.05, "stop": float(scenario.bounds[k, 1]), "num": 60, "scale": "log"}
                for k, n in enumerate(names)
            }
        }
    data["sweep"]["chunk_size"] = 10**6
    data["sweep"].pop("scheduler", None)
    data["sweep"].pop("workers", None)
    data["sweep"].pop("max_cells", None)
    data["adaptation"] = {"method": "none"}
    cfg = parse_config(data)
    assert cfg.sweep is not None
    rows = evaluate_cells(cfg, range(cfg.sweep.n_cells()))
    return columns_for(cfg), rows


__all__ = ["SweepResult", "cell_values", "evaluate_cells", "grid", "parameter_heatmap", "run_sweep"]

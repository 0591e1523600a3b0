"""The cells of a parameter grid: their values, their configs and their closed loops, as rows.

Grid: the axes of ``sweep.axes`` in config order, last axis fastest. An axis is a parameter
(``a``) or a dotted config path (``car.x0``). Cells that share the controller structure (same
builder output apart from θ and x₀) are rolled out as one batch; axes that change the structure
(``car.c``, ``adaptation.horizon``, …) give separate batches. A cell's row depends on its values
only, so whoever computes it (this process, a Dask worker, a resumed sweep) writes the same bytes.

What a cell evaluates: the closed loop with the cell's θ held constant, or, when the config has
online adaptation (``adaptation.method: rfggd``, ``mode: online``, ``horizon > 0``), the adaptive
closed loop. Offline RFGGD iterations are a run-level procedure and are not applied per cell: a
heatmap shows where an initial θ lands (paper Fig. 3).

Rows: the axis columns, ``time_to_infeasibility`` (steps; = steps when never infeasible),
``feasible``, ``reward_sum`` (scenarios with a reward; exactly rounded sum, ``math.fsum``),
``time_to_unsafety`` (where ``sweep.metrics`` lists it: the first step k, at most the time to
infeasibility, whose state x_k has a barrier h < 0; steps + 1 when there is none) and
``status``: ``ok``, or the QP status at the first failing step (``infeasible``, ``unbounded``,
``failed`` for a numerical fault such as a NaN state or a solver failure after the Clarabel
fallback), so faults are recorded, never turned into zeros.

Used by ``rfggd sweep`` (:mod:`rfggd_cli.sweep`, in chunks) and by ``rfggd run`` (the
time-to-infeasibility map behind the RFGGD iterates, :func:`parameter_heatmap`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from rfggd_cli.artifacts import format_cell
from rfggd_cli.chunks import Rows
from rfggd_cli.closed_loop import Rollout, rollout
from rfggd_cli.config import (
    ExperimentConfig,
    SweepConfig,
    axis_target,
    cell_config,
    config_to_dict,
    parse_config,
)
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.online import run_online
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.scenarios import build_scenario

PARAMETER_MAP = (0.05, 60)  # the iterates' background: from 0.05 to the parameter bound, 60 points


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


def wants_unsafety(config: ExperimentConfig) -> bool:
    """Whether the sweep's cells record their time to unsafety (``sweep.metrics`` lists it)."""
    return config.sweep is not None and "time_to_unsafety" in (config.sweep.metrics or ())


def heatmap_columns(config: ExperimentConfig, scenario: Scenario) -> list[str]:
    """The columns of a heatmap's rows (module docstring)."""
    names = list(config.sweep.axes) if config.sweep else []
    has_reward = scenario.reward is not None
    return [
        *names,
        "time_to_infeasibility",
        "feasible",
        *(["reward_sum"] if has_reward else []),
        *(["time_to_unsafety"] if wants_unsafety(config) else []),
        "status",
    ]


def first_unsafe(scenario: Scenario, roll: Rollout, b: int) -> int:
    """The first step k ≤ the time to infeasibility whose state x_k has a barrier h < 0, in a
    recorded rollout; ``steps + 1`` if there is none (as ``Rollout.time_to_unsafe``)."""
    last = min(int(roll.time_to_infeasibility[b]), roll.steps)
    barriers = scenario.controller.barriers
    for k in range(last + 1):
        x = roll.x[k, b : b + 1]
        if np.isfinite(x).all() and min(float(h.value(roll.t[k], x)[0]) for h in barriers) < 0:
            return k
    return roll.steps + 1


def cell_adapts(config: ExperimentConfig) -> bool:
    """Whether a cell runs the adaptive closed loop (online RFGGD with a look-ahead H > 0)."""
    return config.adaptation.is_online() and config.adaptation.horizon > 0


def summary(roll: Rollout, b: int, has_reward: bool, unsafe: int | None = None) -> tuple:
    """The row values of cell ``b`` of a rollout: time to infeasibility, feasible, the reward
    sum (with a reward), the time to unsafety (where given) and the status."""
    tti = int(roll.time_to_infeasibility[b])
    feasible = tti >= roll.steps
    status = "ok" if feasible else QPStatus.label_of(roll.status[tti, b])
    reward = (math.fsum(roll.rewards[:tti, b].tolist()),) if has_reward else ()
    return (tti, feasible, *reward, *(() if unsafe is None else (unsafe,)), status)


def _cells(
    config: ExperimentConfig, indices: Sequence[int], scenario: Scenario | None
) -> tuple[list[tuple], list[tuple[ExperimentConfig, Scenario, np.ndarray]]]:
    """The values of the cells and, per cell, its config, scenario and θ: one config and
    scenario per value of the structural (non-parameter) axes; ``scenario``, the config's own,
    serves when there are none."""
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
    built: dict[tuple[float, ...], tuple[ExperimentConfig, Scenario]] = {}
    if not other_axes and scenario is not None:
        built[()] = (cell_config(config, {}), scenario)
    cells = []
    for vals in values:
        key = tuple(vals[i] for i in other_axes)
        if key not in built:
            cfg = cell_config(config, {names[i]: vals[i] for i in other_axes})
            built[key] = (cfg, build_scenario(cfg))
        cfg, sc = built[key]
        theta = sc.theta_from({targets[i].rsplit(".", 1)[1]: vals[i] for i in param_axes})
        cells.append((cfg, sc, theta))
    return values, cells


def evaluate_cells(
    config: ExperimentConfig, indices: Sequence[int], scenario: Scenario | None = None
) -> Rows:
    """Formatted heatmap rows of the given cells (pure: the same cells give the same rows);
    ``scenario``: the config's, if the caller has built it."""
    values, cells = _cells(config, indices, scenario)
    groups: dict[Any, list[int]] = {}
    for pos, (cfg, sc, _) in enumerate(cells):
        structure = (sc.controller, cfg.dt, cfg.steps, sc.t0, cfg.controller.backend,
                     type(sc.reward), repr(sc.reward))  # fmt: skip
        groups.setdefault((pos,) if cell_adapts(cfg) else structure, []).append(pos)
    out: list[list[str] | None] = [None] * len(values)
    for members in groups.values():
        cfg, sc, _ = cells[members[0]]
        thetas = np.stack([cells[m][2] for m in members])
        safety = wants_unsafety(config)  # (a cell's own config has no sweep block)
        if cell_adapts(cfg):
            res = run_online(sc, cfg.steps, cfg.adaptation.horizon, cfg.adapt_settings(),
                             theta0=thetas[0])  # fmt: skip
            unsafe = first_unsafe(sc, res.roll, 0) if safety else None
            summaries = [summary(res.roll, 0, sc.reward is not None, unsafe)]
        else:
            x0s = np.stack([cells[m][1].x0 for m in members])
            roll = rollout(sc, thetas, cfg.steps, x0=x0s, backend=cfg.controller.backend,
                           record=False, safety=safety)  # fmt: skip
            marks = roll.time_to_unsafe if safety else None
            summaries = [summary(roll, b, sc.reward is not None,
                                 None if marks is None else int(marks[b]))
                         for b in range(len(members))]  # fmt: skip
        for m, summ in zip(members, summaries, strict=True):
            out[m] = [format_cell(v) for v in (*values[m], *summ)]
    return [r for r in out if r is not None]


def _is_int_field(data: dict, dotted: str) -> bool:
    """Whether the config value at a dotted path is an integer (e.g. adaptation.horizon)."""
    node: Any = data
    for key in dotted.split("."):
        node = node[int(key)] if isinstance(node, list) else node.get(key)
    return isinstance(node, int) and not isinstance(node, bool)


def chunk_task(config_data: dict, indices: list[int]) -> Rows:
    """Dask task: rebuild the config from plain data (picklable) and evaluate the cells."""
    return evaluate_cells(parse_config(config_data), indices)


def parameter_heatmap(
    config: ExperimentConfig, scenario: Scenario, points: np.ndarray | None = None
) -> tuple[list[str], Rows]:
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
        start, num = PARAMETER_MAP
        data["sweep"] = {
            "axes": {
                n: {"start": start, "stop": float(scenario.bounds[k, 1]), "num": num,
                    "scale": "log"}
                for k, n in enumerate(names)
            }
        }  # fmt: skip
    data["sweep"]["chunk_size"] = 10**6
    data["sweep"].pop("scheduler", None)
    data["sweep"].pop("workers", None)
    data["sweep"].pop("max_cells", None)
    data["adaptation"] = {"method": "none"}
    cfg = parse_config(data)
    assert cfg.sweep is not None
    rows = evaluate_cells(cfg, range(cfg.sweep.n_cells()), scenario)
    return heatmap_columns(cfg, scenario), rows


__all__ = [
    "cell_adapts",
    "cell_values",
    "chunk_task",
    "evaluate_cells",
    "grid",
    "heatmap_columns",
    "parameter_heatmap",
    "summary",
]

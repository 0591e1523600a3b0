r"""Paper Fig. 2: car position x(t) between the rear vehicle at t and the front vehicle at
1 + c t (``trajectory.png`` of a car run).

The safe gap h₁ = x − t ≥ 0, h₂ = 1 + c t − x ≥ 0 is shaded; each run ends at its first
infeasible step k, marked with an ×.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import csv_column, flags, n_rows, number, require
from rfggd_cli.plots.style import (
    cycle_colour,
    grid_lines,
    labelled,
    legend_below,
    params_text,
    png_figure,
    run_title,
)
from rfggd_cli.rundir import TRAJECTORY, TRAJECTORY_INITIAL


def _car_run(path: Path) -> dict[str, Any]:
    """A car trajectory cut at its first infeasible step.

    Returns ``t``, ``x``, ``step`` (arrays, shape (n,)) and ``infeasible`` (row index of the
    first infeasible step, or None when the run stayed feasible).
    """
    table = read_csv(path)
    require(table, ("t", "x"), path)
    n = n_rows(table)
    step = csv_column(table, "step") if "step" in table else np.arange(n, dtype=float)
    bad = np.flatnonzero(~flags(table, "feasible", default=True))
    infeasible = int(bad[0]) if bad.size else None
    end = n if infeasible is None else infeasible + 1
    return {
        "t": csv_column(table, "t")[:end],
        "x": csv_column(table, "x")[:end],
        "step": step[:end],
        "infeasible": infeasible,
    }


def _car_time_span(runs: Sequence[dict[str, Any]], c: float) -> float:
    """Right end of the time axis: the longest run, stretched to where the gap closes
    (t = 1/(1 − c)) when that is near."""
    ends = [float(np.nanmax(run["t"])) for run in runs if np.isfinite(run["t"]).any()]
    t_end = max(ends, default=1.0) or 1.0
    if c < 1.0 and 1.0 / (1.0 - c) <= 1.5 * t_end:
        t_end = max(t_end, 1.0 / (1.0 - c))
    return t_end


def _draw_car_corridor(ax: Axes, c: float, t_end: float) -> None:
    """Rear vehicle at t, front vehicle at 1 + c t and the safe gap between them."""
    t = np.linspace(0.0, t_end, 240)
    rear, front = t, 1.0 + c * t
    ax.fill_between(
        t,
        rear,
        front,
        where=front >= rear,
        interpolate=True,
        color="tab:green",
        alpha=0.12,
        linewidth=0,
        label="safe gap",
    )
    ax.plot(t, rear, color="0.35", linewidth=1.2, label="rear vehicle (t)")
    ax.plot(
        t, front, color="0.35", linewidth=1.2, linestyle="--", label=f"front vehicle (1 + {c:g} t)"
    )


def _draw_car_run(ax: Axes, label: str, run: dict[str, Any], index: int) -> None:
    """One trajectory x(t); its infeasible end marked with × and the step named in its legend
    entry (a label next to the end was crossed by the vehicles' lines)."""
    colour = cycle_colour(index)
    k = run["infeasible"]
    finite = np.flatnonzero(np.isfinite(run["t"]) & np.isfinite(run["x"]))
    if k is None:
        label = f"{label}, feasible throughout"
    else:
        step = run["step"][k]
        label = f"{label}, infeasible at step {int(step) if np.isfinite(step) else k}"
    ax.plot(run["t"], run["x"], color=colour, linewidth=1.6, label=label)
    if k is None or not finite.size:
        return
    end = int(finite[-1])
    ax.plot(run["t"][end], run["x"][end], marker="x", color=colour, markersize=9, mew=2)


def plot_car_trajectories(
    traj_paths: Sequence[tuple[str, Path]], out: Path, *, c: float, title: str | None = None
) -> Path:
    """Paper Fig. 2: car position x (m) against time t (s) for one or several labelled runs.

    traj_paths: ``(label, trajectory.csv)`` pairs; c: front-vehicle speed (the front vehicle
    is at 1 + c t, the rear one at t). Each run ends at its first infeasible step, marked with
    an ×; its legend entry ends "infeasible at step k". Returns ``out``.
    """
    out = Path(out)
    runs = [(label, _car_run(Path(path))) for label, path in traj_paths]
    with png_figure(out) as (_, ax):
        _draw_car_corridor(ax, c, _car_time_span([run for _, run in runs], c))
        for index, (label, run) in enumerate(runs):
            _draw_car_run(ax, label, run, index)
        ax.set_xlim(left=0.0)
        ax.set(xlabel="time t (s)", ylabel="position x (m)", title=title or f"car, c = {c:g}")
        grid_lines(ax)
        legend_below(ax)
    return out


def _car_speed(metrics: Mapping[str, Any], trajectory_csv: Path) -> float:
    """The front vehicle's speed c: metrics info, else the trajectory's ``front`` column."""
    info = metrics.get("info") or {}
    if info.get("c") is not None:
        return number(info["c"], 0.3)
    table = read_csv(trajectory_csv)
    t, front = csv_column(table, "t"), csv_column(table, "front")
    usable = np.isfinite(t) & np.isfinite(front) & (t > 0)
    return float(np.median((front[usable] - 1.0) / t[usable])) if usable.any() else 0.3


def redraw_car(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """trajectory.png of a car run (with the initial-θ run when it was recorded)."""
    if not (run_dir / TRAJECTORY).is_file():
        return []
    names = [str(name) for name in metrics.get("param_names") or ("a", "b")]
    final, initial = run_dir / TRAJECTORY, run_dir / TRAJECTORY_INITIAL
    if initial.is_file():
        runs = [
            (labelled("initial θ", params_text(initial, names)), initial),
            (labelled("adapted θ", params_text(final, names)), final),
        ]
    else:
        runs = [(labelled("θ", params_text(final, names)), final)]
    out = run_dir / "trajectory.png"
    return [
        plot_car_trajectories(
            runs, out, c=_car_speed(metrics, final), title=run_title(metrics) or None
        )
    ]

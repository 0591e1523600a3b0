r"""``bounds.png``: a run whose QP has input bounds — the inputs against their bounds, where the
bounds were active, and which constraints limited the failing steps.

* One panel per bounded input: u_j(t) and its bounds, read back from the bound rows' margins
  (u ≤ ū has margin ū − u, so ū = u + e), with the steps where a bound is active (e ≤
  ``ACTIVE_MARGIN``) marked on the bound line.
* The last panel: the limiting constraints, one row of the plot per QP row name. For an offline
  adaptation (``iterations.csv``) every candidate that failed is a marker at (its failing step,
  each of its limiting rows), coloured by iteration; for an online run, every control step whose
  look-ahead was infeasible is a marker at (that step, each limiting row of its look-ahead);
  the run's own failing step (if any) is a black cross on its limiting rows. A run where none
  of these names a row (feasible throughout, no candidate failed) has no such panel, and its
  title says "inputs and bounds".

Drawn for every scenario whose trajectory has bound rows (``margin_<input>_max``/``_min``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import csv_column, flags
from rfggd_cli.plots.style import cycle_colour, grid_lines, outside_legend, png_figure, run_title
from rfggd_cli.plots.trajectory import ACTIVE_MARGIN
from rfggd_cli.rundir import ITERATIONS, TRAJECTORY

PANEL_HEIGHT = 1.9  # inches per panel


def bounded_inputs(table: Mapping[str, Sequence[str]]) -> list[str]:
    """Inputs with at least one bound row, in column order."""
    names: list[str] = []
    for column in table:
        for side in ("_max", "_min"):
            if column.startswith("margin_") and column.endswith(side):
                name = column[len("margin_") : -len(side)]
                if name in table and name not in names:
                    names.append(name)
    return names


def _limits(cells: Sequence[str]) -> list[list[str]]:
    return [[n for n in cell.split(";") if n] for cell in cells]


def plot_bounds(
    trajectory_csv: Path,
    out: Path,
    *,
    iterations_csv: Path | None = None,
    heading: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Path:
    """The figure of the module docstring (``heading``: the run's title, after what it shows;
    ``units``: input name -> unit, for the axis labels); returns ``out``."""
    trajectory_csv, out = Path(trajectory_csv), Path(out)
    table = read_csv(trajectory_csv)
    inputs = bounded_inputs(table)
    t = csv_column(table, "t")
    rows = [c.removeprefix("margin_") for c in table if c.startswith("margin_")]
    limited = _limited(table, iterations_csv)
    n = len(inputs) + limited
    with png_figure(out, nrows=n, figsize=(6.4, PANEL_HEIGHT * n + 0.6)) as (_, axes):
        axes = np.atleast_1d(axes)
        for ax, name in zip(axes, inputs, strict=False):
            u = csv_column(table, name)
            ax.plot(t, u, color="C0", linewidth=1.2, label=name)
            for side, sign, colour in (("max", 1.0, "C3"), ("min", -1.0, "C2")):
                key = f"margin_{name}_{side}"
                if key not in table:
                    continue
                margin = csv_column(table, key)
                bound = u + sign * margin
                ax.plot(
                    t, bound, color=colour, linestyle="--", linewidth=1.0, label=f"{side} bound"
                )
                active = np.isfinite(margin) & (margin <= ACTIVE_MARGIN)
                if active.any():
                    ax.plot(t[active], bound[active], "|", color=colour, markersize=6,
                            label=f"{side} bound active")  # fmt: skip
            unit = (units or {}).get(name)
            ax.set(ylabel=f"{name} ({unit})" if unit else name)
            grid_lines(ax)
            outside_legend(ax)
        if limited:
            limit_ax = axes[-1]
            index = {name: i for i, name in enumerate(rows)}
            _draw_limiting(limit_ax, table, t, index, iterations_csv)
            limit_ax.set_yticks(range(len(rows)), rows)
            limit_ax.set_ylim(-0.5, len(rows) - 0.5)
            limit_ax.set(xlabel="time t (s)", ylabel="limiting rows")
            grid_lines(limit_ax)
        else:
            axes[-1].set(xlabel="time t (s)")
        what = "inputs, bounds and limiting constraints" if limited else "inputs and bounds"
        axes[0].set_title(f"{what}, {heading}" if heading else what)
    return out


def _limited(table: Mapping[str, Sequence[str]], iterations_csv: Path | None) -> bool:
    """Whether the limiting panel has anything to show: a limiting row of a failed candidate
    (iterations.csv), of an infeasible look-ahead, or of the run's failing step."""
    cells = list(table.get("limiting", ())) + list(table.get("lookahead_limiting", ()))
    if iterations_csv is not None and Path(iterations_csv).is_file():
        cells += list(read_csv(Path(iterations_csv)).get("limiting", ()))
    return any(_limits(cells))


def _draw_limiting(
    ax: Any,
    table: Mapping[str, Sequence[str]],
    t: np.ndarray,
    index: Mapping[str, int],
    iterations_csv: Path | None,
) -> None:
    """The limiting-constraints panel (module docstring)."""
    dt = float(np.nanmedian(np.diff(t))) if t.size > 1 else 1.0
    if iterations_csv is not None and Path(iterations_csv).is_file():
        it = read_csv(Path(iterations_csv))
        if "limiting" in it:
            T = csv_column(it, "time_to_infeasibility")
            iteration = csv_column(it, "iteration")
            top = max(float(np.nanmax(iteration)), 1.0) if iteration.size else 1.0
            for k, names in enumerate(_limits(it["limiting"])):
                ys = [index[n] for n in names if n in index]
                if ys:
                    colour = (0.1 + 0.8 * iteration[k] / top,) * 2 + (0.9,)
                    ax.plot([T[k] * dt] * len(ys), ys, "o", color=colour, markersize=4)
            ax.plot([], [], "o", color="0.5", markersize=4, label="candidates (darker: earlier)")
    elif "lookahead_limiting" in table:
        for k, names in enumerate(_limits(table["lookahead_limiting"])):
            ys = [index[n] for n in names if n in index]
            if ys:
                ax.plot([t[k]] * len(ys), ys, ".", color=cycle_colour(1), markersize=4)
        ax.plot([], [], ".", color=cycle_colour(1), label="look-ahead infeasible")
    failed = np.flatnonzero(~flags(table, "feasible", default=True))
    if failed.size and "limiting" in table:
        k = int(failed[0])
        ys = [index[n] for n in _limits(table["limiting"])[k] if n in index]
        ax.plot([t[k]] * len(ys), ys, "x", color="k", markersize=9, mew=2,
                label="the run's failing step")  # fmt: skip
    if ax.get_legend_handles_labels()[0]:
        outside_legend(ax)


def redraw_bounds(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``bounds.png`` of a run directory whose QP has input bounds (else nothing)."""
    trajectory = run_dir / TRAJECTORY
    if not trajectory.is_file() or not bounded_inputs(read_csv(trajectory)):
        return []
    iterations = run_dir / ITERATIONS
    heading = run_title(metrics)
    return [
        plot_bounds(
            trajectory,
            run_dir / "bounds.png",
            iterations_csv=iterations if iterations.is_file() else None,
            heading=heading or None,
            units=(metrics.get("info") or {}).get("units") or {},
        )
    ]

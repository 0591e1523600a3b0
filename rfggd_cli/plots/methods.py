r"""``best_so_far.png``: a method comparison — the best objective found against the budget used.

One line per method: at every budget b (a log-spaced grid from 1 to the largest budget used),
the median over seeds of the best objective found within b rollouts, with the inter-quartile
band (25–75 %) shaded; deterministic methods (one seed) have no band. The objective is the
lexicographic order of :func:`rfggd_cli.adapt.assess.objective`: time to infeasibility T below
the horizon, then T + ½ for feasible runs and up to T + 2 with the reward; a dotted line marks
the horizon.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import csv_column, number, require
from rfggd_cli.plots.style import (
    cycle_colour,
    grid_lines,
    legend_below,
    log_scale,
    png_figure,
    run_title,
)
from rfggd_cli.rundir import BEST_SO_FAR

GRID_POINTS = 200  # budget points of the median curves


def best_so_far_curves(best_so_far_csv: Path) -> dict[str, dict[str, np.ndarray]]:
    """Per method: ``budget`` (k,), and ``median``, ``q1``, ``q3`` (k,) of the best objective
    found within that budget over the method's seeds (NaN before a seed's first evaluation)."""
    path = Path(best_so_far_csv)
    table = read_csv(path)
    require(table, ("method", "seed", "budget_used", "best_objective"), path)
    used, best = csv_column(table, "budget_used"), csv_column(table, "best_objective")
    top = float(np.nanmax(used)) if used.size else 1.0
    grid = np.geomspace(1.0, max(top, 1.0), GRID_POINTS)
    curves: dict[str, dict[str, np.ndarray]] = {}
    keys = list(zip(table["method"], table["seed"], strict=True))
    for method in dict.fromkeys(table["method"]):
        lines = []
        for seed in dict.fromkeys(s for m, s in keys if m == method):
            rows = [i for i, k in enumerate(keys) if k == (method, seed)]
            x, y = used[rows], best[rows]
            at = np.searchsorted(x, grid, side="right") - 1  # last evaluation within the budget
            lines.append(np.where(at >= 0, y[np.maximum(at, 0)], np.nan))
        stack = np.array(lines)
        with np.errstate(all="ignore"):
            q1, med, q3 = (np.nanpercentile(stack, q, axis=0) for q in (25, 50, 75))
        curves[method] = {"budget": grid, "median": med, "q1": q1, "q3": q3, "seeds": len(lines)}
    return curves


def plot_best_so_far(
    best_so_far_csv: Path,
    out: Path,
    *,
    horizon: int | None = None,
    title: str | None = None,
    charge: float | None = None,
) -> Path:
    """The figure of the module docstring; returns ``out``. ``charge``: the rollouts a
    sensitivity pass was charged (metrics.json's ``sensitivity_cost``), named on the x axis."""
    out = Path(out)
    curves = best_so_far_curves(Path(best_so_far_csv))
    with png_figure(out) as (_, ax):
        for i, (method, c) in enumerate(curves.items()):
            colour = cycle_colour(i)
            seeds = f"{c['seeds']} seed{'s' if c['seeds'] != 1 else ''}"
            ax.plot(c["budget"], c["median"], color=colour, linewidth=1.5,
                    label=f"{method} ({seeds})")  # fmt: skip
            if c["seeds"] > 1:
                ax.fill_between(c["budget"], c["q1"], c["q3"], color=colour, alpha=0.18,
                                linewidth=0)  # fmt: skip
        if horizon is not None:
            ax.axhline(horizon, color="0.35", linestyle=":", linewidth=1, label="horizon")
        log_scale(ax, "x")
        ax.set(
            xlabel=budget_label(charge),
            ylabel="best objective (time to infeasibility, then reward)",
            title=title or "best objective so far (median, inter-quartile band)",
        )
        grid_lines(ax)
        legend_below(ax)
    return out


def budget_label(charge: float | None) -> str:
    """The x label: rollouts, and what a sensitivity pass was charged when it is known."""
    if charge is None or not np.isfinite(charge):
        return "budget used (rollouts; a sensitivity pass as compare.md says)"
    return f"budget used (rollouts; a sensitivity pass charged {charge:.3g})"


def redraw_best_so_far(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``best_so_far.png`` of a method comparison."""
    steps = number(metrics.get("max_steps"), float("nan"))
    charge = number(metrics.get("sensitivity_cost"), float("nan"))
    heading = run_title(metrics)
    return [
        plot_best_so_far(
            run_dir / BEST_SO_FAR,
            run_dir / "best_so_far.png",
            horizon=int(steps) if np.isfinite(steps) else None,
            title=f"best objective so far, {heading}" if heading else None,
            charge=charge if np.isfinite(charge) else None,
        )
    ]

r"""``robustness.png``: θ on Monte Carlo samples of a wrong model — empirical CDFs.

Left: the fraction of samples whose QP became infeasible within k steps, against k, one line
per θ (initial, adapted, robust); right: the fraction that had left the safe set (a true barrier
below 0) within k steps. A line that stays at 0 is a θ that survived every sample; the value at
the horizon is the infeasible (unsafe) fraction, also printed in the legend. Read from
``robustness.csv``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import number, require
from rfggd_cli.plots.style import cycle_colour, grid_lines, outside_legend, png_figure, run_title
from rfggd_cli.rundir import ROBUSTNESS

PANEL_FIGSIZE = (9.6, 4.0)  # inches, the two CDF panels
LINESTYLES = ("-", "--", ":")  # θ after θ: lines that coincide stay visible


def failure_cdfs(robustness_csv: Path, steps: int) -> dict[str, dict[str, np.ndarray]]:
    """Per θ label: ``k`` (0 … steps) and the fractions ``infeasible``, ``unsafe`` within k."""
    path = Path(robustness_csv)
    table = read_csv(path)
    require(table, ("theta", "time_to_infeasibility", "time_to_unsafe"), path)
    k = np.arange(steps + 1)
    out: dict[str, dict[str, np.ndarray]] = {}
    for label in dict.fromkeys(table["theta"]):
        rows = [i for i, v in enumerate(table["theta"]) if v == label]
        T = np.array([int(table["time_to_infeasibility"][i]) for i in rows])
        U = np.array([int(table["time_to_unsafe"][i]) for i in rows])
        out[label] = {
            "k": k,
            "infeasible": ((T[None, :] <= k[:, None]) & (T[None, :] < steps)).mean(axis=1),
            "unsafe": (U[None, :] <= k[:, None]).mean(axis=1),
        }
    return out


def plot_robustness(
    robustness_csv: Path, out: Path, *, steps: int, dt: float | None = None,
    title: str | None = None,
) -> Path:  # fmt: skip
    """The figure of the module docstring; returns ``out``."""
    out = Path(out)
    cdfs = failure_cdfs(Path(robustness_csv), steps)
    scale = dt if dt else 1.0
    unit = "time t (s)" if dt else "step k"
    with png_figure(out, ncols=2, figsize=PANEL_FIGSIZE) as (fig, axes):
        for i, (label, c) in enumerate(cdfs.items()):
            for ax, key in zip(axes, ("infeasible", "unsafe"), strict=True):
                ax.step(c["k"] * scale, c[key], where="post", color=cycle_colour(i),
                        linestyle=LINESTYLES[i % len(LINESTYLES)], linewidth=2.2 - 0.5 * (i % 3),
                        label=f"{label}: {100 * c[key][-1]:.1f} % {key}")  # fmt: skip
        axes[0].set(xlabel=unit, ylabel="fraction of samples", title="QP infeasible within t")
        axes[1].set(xlabel=unit, ylabel="fraction of samples", title="unsafe (h < 0) within t")
        for ax in axes:
            ax.set_ylim(-0.02, 1.02)
            grid_lines(ax)
            outside_legend(ax)
        fig.suptitle(title or "robustness on Monte Carlo samples of the true system")
    return out


def redraw_robustness(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``robustness.png`` of a run with an uncertainty block."""
    steps = number(metrics.get("max_steps"), float("nan"))
    if not np.isfinite(steps):
        table = read_csv(run_dir / ROBUSTNESS)
        steps = max(int(v) for v in table["time_to_infeasibility"])
    heading = run_title(metrics)
    return [
        plot_robustness(
            run_dir / ROBUSTNESS,
            run_dir / "robustness.png",
            steps=int(steps),
            dt=number(metrics.get("dt"), 0.0) or None,
            title=f"robustness on Monte Carlo samples, {heading}" if heading else None,
        )
    ]

r"""The generic figures of any scenario's run: its trajectory and its certificates over time.

* ``trajectory.png`` (:func:`plot_trajectory`): the state coordinates x_i(t) (top) and the
  inputs u_j(t) (bottom) with their bounds where the QP has bound rows. A bound is read back
  from the row's margin (u ≤ u_hi has margin e = u_hi − u, so u_hi = u + e; likewise
  u_lo = u − e), which also draws time-varying bounds; steps where a bound is active (e ≤
  ``ACTIVE_MARGIN``) are marked.
* ``barriers.png`` (:func:`plot_barriers`): the barrier and Lyapunov values (top) and every QP
  row's margin e_j = h_G,j − G_j z* (bottom) against time.

In both, the first infeasible step (if any) is a vertical dash-dotted line. Drawn for scenarios
without figures of their own (and for trajectories of compare directories), from
``trajectory.csv`` and the names recorded in ``metrics.json`` (``states``, ``inputs``,
``certificates``); without them the columns are inferred (series before the first
``margin_`` column, margins after).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import csv_column, flags, horizon_files, require
from rfggd_cli.plots.style import (
    cycle_colour,
    grid_lines,
    outside_legend,
    png_figure,
    row_style,
    run_title,
)
from rfggd_cli.rundir import TRAJECTORY, TRAJECTORY_INITIAL

ACTIVE_MARGIN = 1e-9  # a bound row with a margin at most this is active
TRAJECTORY_FIGSIZE = (6.4, 5.6)  # inches, two stacked panels
_NOT_SERIES = {"step", "t", "feasible", "status"}


def _names(metrics: Mapping[str, Any], key: str) -> list[str] | None:
    names = metrics.get(key)
    return [str(n) for n in names] if isinstance(names, list) else None


def _inferred(table: Mapping[str, Sequence[str]]) -> list[str]:
    """Series columns of a trajectory without recorded names: those before the first margin."""
    cols = list(table)
    first = next((i for i, c in enumerate(cols) if c.startswith("margin_")), len(cols))
    return [c for c in cols[:first] if c not in _NOT_SERIES]


def _failing_time(table: Mapping[str, Sequence[str]]) -> float | None:
    """Time of the first infeasible step, or None."""
    bad = np.flatnonzero(~flags(table, "feasible", default=True))
    return float(csv_column(table, "t")[bad[0]]) if bad.size else None


def _mark_failure(ax: Axes, t_fail: float | None, colour: str) -> None:
    if t_fail is not None:
        # dash-dot: a style no row of barriers.png has (row_style: -, --, :, then markers)
        ax.axvline(t_fail, color=colour, linestyle="-.", linewidth=1.2, label="first infeasible")


def _draw_bounds(ax: Axes, table: Mapping[str, Sequence[str]], name: str, colour: str) -> None:
    """Bounds of input ``name`` read back from its rows' margins, and where they are active."""
    t, u = csv_column(table, "t"), csv_column(table, name)
    for side, sign in (("max", 1.0), ("min", -1.0)):
        margin = csv_column(table, f"margin_{name}_{side}")
        if f"margin_{name}_{side}" not in table:
            continue
        ax.plot(t, u + sign * margin, color=colour, linestyle="--", linewidth=0.9, alpha=0.8)
        active = np.isfinite(margin) & (margin <= ACTIVE_MARGIN)
        if active.any():
            ax.plot(t[active], u[active], "|", color=colour, markersize=5, alpha=0.7)


def unit_groups(names: Sequence[str], units: Mapping[str, str]) -> list[tuple[list[str], str]]:
    """The panels of ``names``: those of one declared unit share a panel (in the order of their
    first name), those without a unit share one more; ``(names, unit or "")`` per panel."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(units.get(name, ""), []).append(name)
    return [(group, unit) for unit, group in groups.items()]


def _axis_text(kind: str, group: Sequence[str], unit: str) -> str:
    """A panel's y label: "v (m/s)", "px, py (m)", or ``kind`` for names without a unit."""
    return f"{', '.join(group)} ({unit})" if unit else kind


def plot_trajectory(
    trajectory_csv: Path,
    out: Path,
    *,
    states: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    signals: Sequence[str] = (),
    units: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Path:
    """States (top), the run-time signals (state columns the controller reads but no dynamics
    moves) and the inputs with their bounds (bottom) against time t (s), one panel per declared
    unit (``units``: name -> unit, e.g. ``system.units``; the names without one share a
    panel "state", "signal" or "input"), so that every axis holds one unit; returns ``out``.

    states/inputs: the column names (default: inferred, all series in the top panel).
    """
    trajectory_csv, out = Path(trajectory_csv), Path(out)
    table = read_csv(trajectory_csv)
    require(table, ("t",), trajectory_csv)
    t = csv_column(table, "t")
    if states is None:
        states, inputs = _inferred(table), []
    units = dict(units or {})
    signals = [s for s in signals if s in table]
    states = [s for s in states if s in table and s not in signals]
    inputs = [u for u in (inputs or ()) if u in table]
    panels = [("state", g, unit, "-") for g, unit in unit_groups(states, units)]
    panels += [("signal", g, unit, "-.") for g, unit in unit_groups(signals, units)]
    panels += [("input", g, unit, "-") for g, unit in unit_groups(inputs, units)]
    rows = max(2, len(panels))
    size = (TRAJECTORY_FIGSIZE[0], TRAJECTORY_FIGSIZE[1] * rows / 2)
    with png_figure(out, nrows=rows, figsize=size) as (_, axes):
        t_fail = _failing_time(table)
        colours = {name: cycle_colour(i) for i, name in enumerate(states)}
        colours |= {name: cycle_colour(i) for i, name in enumerate(signals)}
        colours |= {name: cycle_colour(j) for j, name in enumerate(inputs)}
        for ax, (kind, group, unit, style) in zip(axes, panels, strict=False):
            for name in group:
                ax.plot(t, csv_column(table, name), color=colours[name], linewidth=1.2,
                        linestyle=style, label=name)  # fmt: skip
                if kind == "input":
                    _draw_bounds(ax, table, name, colours[name])
            text = _axis_text(kind, group, unit)
            if kind == "input":
                text = f"{text}, bounds dashed" if unit else "input (bounds dashed)"
            ax.set(ylabel=text)
        for ax in axes:
            _mark_failure(ax, t_fail, "0.3")
            grid_lines(ax)
            if ax.get_legend_handles_labels()[0]:
                outside_legend(ax)
        axes[0].set(title=title or "trajectory")
        axes[-1].set(xlabel="time t (s)")
    return out


def plot_barriers(
    traj_paths: Sequence[tuple[str, Path]],
    out: Path,
    *,
    certificates: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Barrier/Lyapunov values (top) and QP row margins (bottom) against time, one colour per
    labelled run and one line style per certificate (top) or row (bottom) (with one run, a
    colour per row; :func:`~rfggd_cli.plots.style.row_style` keeps every series distinct);
    returns ``out``."""
    out = Path(out)
    runs = []
    for label, path in traj_paths:
        table = read_csv(Path(path))
        require(table, ("t",), Path(path))
        runs.append((label, table))
    with png_figure(out, nrows=2, figsize=TRAJECTORY_FIGSIZE) as (_, axes):
        top, bottom = axes
        for index, (label, table) in enumerate(runs):
            colour = cycle_colour(index) if len(runs) > 1 else None
            t = csv_column(table, "t")
            names = [c for c in (certificates or _inferred(table)) if c in table]
            margins = [c for c in table if c.startswith("margin_")]
            for k, name in enumerate(names):
                style, marker = row_style(k if colour else k // 10)
                shown = name if len(runs) == 1 else f"{label}: {name}"
                top.plot(
                    t,
                    csv_column(table, name),
                    color=colour or cycle_colour(k),
                    linestyle=style,
                    marker=marker,
                    markevery=max(1, t.size // 12),
                    markersize=3.5,
                    linewidth=1.1,
                    label=shown,
                )
            for k, name in enumerate(margins):
                style, marker = row_style(k if colour else k // 10)
                shown = name.removeprefix("margin_")
                shown = shown if len(runs) == 1 else f"{label}: {shown}"
                bottom.plot(
                    t,
                    csv_column(table, name),
                    color=colour or cycle_colour(k),
                    linestyle=style,
                    marker=marker,
                    markevery=max(1, t.size // 12),
                    markersize=3.5,
                    linewidth=1.0,
                    label=shown,
                )
            for ax in axes:
                _mark_failure(ax, _failing_time(table), colour or "0.3")
        top.axhline(0.0, color="0.5", linewidth=0.8)
        bottom.axhline(0.0, color="0.5", linewidth=0.8)
        top.set(ylabel="barrier / Lyapunov value", title=title or "certificates")
        bottom.set(xlabel="time t (s)", ylabel="QP row margin e = h − Gz")
        for ax in axes:
            grid_lines(ax)
            if ax.get_legend_handles_labels()[0]:
                outside_legend(ax)
    return out


def redraw_generic(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``trajectory.png`` and ``barriers.png`` of a run directory; ``barriers.png`` over every
    horizon of a compare directory."""
    heading = run_title(metrics)
    certificates = _names(metrics, "certificates")
    runs = [(f"H = {h}", path) for h, path in horizon_files(run_dir)]
    if runs:
        return [
            plot_barriers(
                runs, run_dir / "barriers.png", certificates=certificates, title=heading or None
            )
        ]
    trajectory = run_dir / TRAJECTORY
    if not trajectory.is_file():
        return []
    runs = [("θ", trajectory)]
    initial = run_dir / TRAJECTORY_INITIAL
    if initial.is_file():
        runs = [("initial θ", initial), ("final θ", trajectory)]
    return [
        plot_trajectory(
            trajectory,
            run_dir / "trajectory.png",
            states=_names(metrics, "states"),
            inputs=_names(metrics, "inputs"),
            signals=_names(metrics, "signals") or (),
            units=(metrics.get("info") or {}).get("units") or {},
            title=heading or None,
        ),
        plot_barriers(
            runs, run_dir / "barriers.png", certificates=certificates, title=heading or None
        ),
    ]

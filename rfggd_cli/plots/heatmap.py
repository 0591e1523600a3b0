r"""Paper Fig. 3: time to infeasibility T(θ) in steps over a sweep grid (``heatmap.png``).

One cell per grid point, cell edges at the midpoints between grid values (geometric midpoints
on a log axis); a one-axis sweep is a line plot; more than two axes show the plane of the first
two at the first value of the others. The drawn mesh is the CSV's grid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import QuadMesh

from rfggd_cli.artifacts import read_csv
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.read import (
    TTI,
    csv_column,
    floats,
    fmt,
    n_rows,
    number,
    read_config,
    require,
)
from rfggd_cli.plots.style import (
    FIGSIZE,
    HEADROOM,
    grid_lines,
    log_scale,
    outside_legend,
    png_figure,
    run_title,
)
from rfggd_cli.rundir import HEATMAP

FLOOR = 0.04  # y range below zero of a line of steps, of its top: room for markers at 0
GEOMETRIC_RTOL = 1e-6  # relative tolerance on constant log-steps of a geometric (log) axis
CMAP = matplotlib.colormaps["viridis"].with_extremes(bad="0.82")
_NON_RATE_AXES = {"dt": "s", "steps": "steps"}
_CONFIG_UNITS = {"x0": "m", "c": "m/s", "horizon": "steps", "dt": "s", "steps": "steps"}


def _axis_index(cells: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values of one sweep axis and each row's position among them.

    Numeric axes are sorted ascending (float array); anything else keeps the order of first
    appearance (object array of strings). Returns (values, index), index of shape (rows,).
    """
    numbers = floats(cells)
    if np.isfinite(numbers).all():
        values, index = np.unique(numbers, return_inverse=True)
        return values, np.asarray(index).reshape(-1)
    labels = list(dict.fromkeys(cells))
    lookup = {label: i for i, label in enumerate(labels)}
    return np.array(labels, dtype=object), np.array([lookup[cell] for cell in cells], dtype=int)


def heatmap_grid(
    heatmap_csv: Path, column: str = TTI
) -> tuple[list[str], list[np.ndarray], np.ndarray]:
    """A sweep's ``heatmap.csv`` as a dense grid of ``column`` (a per-cell metric).

    The axis columns are the columns before ``time_to_infeasibility``. Returns
    ``(axis_names, axis_values, values)``: ``axis_values[d]`` holds the distinct values of axis
    d (sorted when numeric) and ``values`` has shape ``(len(axis_values[0]), ...)`` with
    ``values[i, j, ...]`` the ``column`` value (the time to infeasibility, steps, by
    default) of the row whose axis 0 equals
    ``axis_values[0][i]``, axis 1 equals ``axis_values[1][j]``, …; grid points without a row
    are NaN. The row order of the file does not matter.
    """
    heatmap_csv = Path(heatmap_csv)
    return grid_of(read_csv(heatmap_csv), heatmap_csv, column)


def grid_of(
    table: Mapping[str, Sequence[str]], heatmap_csv: Path, column: str = TTI
) -> tuple[list[str], list[np.ndarray], np.ndarray]:
    """:func:`heatmap_grid` of a table already read from ``heatmap_csv``."""
    require(table, (TTI, column), heatmap_csv)
    names = list(table)[: list(table).index(TTI)]
    if not names:
        raise ConfigError(f"{heatmap_csv}: expected axis columns before {TTI}, got none")
    if n_rows(table) == 0:
        raise ConfigError(f"{heatmap_csv}: expected at least one grid point, got none")
    axes = [_axis_index(table[name]) for name in names]
    values = np.full(tuple(len(axis_values) for axis_values, _ in axes), np.nan)
    values[tuple(index for _, index in axes)] = csv_column(table, column)
    return names, [axis_values for axis_values, _ in axes], values


def axis_label(name: str) -> str:
    """An axis label with units: class-K rates (parameter names) are in 1/s."""
    if "." not in name:
        unit = _NON_RATE_AXES.get(name, "1/s")
    elif name.startswith("controller.params."):
        unit = "1/s"
    else:
        unit = _CONFIG_UNITS.get(name.rsplit(".", 1)[-1], "")
    return f"{name} ({unit})" if unit else name


def _is_geometric(values: np.ndarray) -> bool:
    """True for ≥ 3 positive values with a constant ratio but no constant difference (log axis)."""
    if values.dtype == object or values.size < 3 or not (values > 0).all():
        return False
    steps = np.diff(values)
    ratios = np.diff(np.log(values))
    return bool(
        np.allclose(ratios, ratios[0], rtol=GEOMETRIC_RTOL) and not np.allclose(steps, steps[0])
    )


def _cell_edges(centres: np.ndarray, *, log: bool) -> np.ndarray:
    """Cell edges at the midpoints between grid values (geometric midpoints on a log axis),
    the outer edges mirrored; shape (n + 1,)."""
    if centres.size == 1:
        centre = float(centres[0])
        return np.array([centre / 2, centre * 2]) if log else np.array([centre - 0.5, centre + 0.5])
    x = np.log(centres) if log else centres.astype(float)
    mid = (x[1:] + x[:-1]) / 2
    edges = np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])
    return np.exp(edges) if log else edges


def _axis_coordinates(values: np.ndarray) -> tuple[np.ndarray, list[str] | None, bool]:
    """Plot coordinates of one axis: (coordinates, tick labels for a categorical axis, log)."""
    if values.dtype == object:
        return np.arange(values.size, dtype=float), [str(v) for v in values], False
    return values.astype(float), None, _is_geometric(values)


def draw_heatmap_mesh(
    ax: Axes,
    axis_names: Sequence[str],
    axis_values: Sequence[np.ndarray],
    values_2d: np.ndarray,
    *,
    vmax: float | None = None,
    vmin: float = 0.0,
    cmap: Any = CMAP,
    steps: bool = True,
) -> QuadMesh:
    """Draw ``values_2d[i, j]`` (shape (n0, n1)) as a cell at (axis 0 = x_i, axis 1 = y_j).

    Colour = the value (the time to infeasibility) from ``vmin`` to ``vmax`` (default: 0 to
    the largest value; a count of ``steps``: at least 1); NaN cells are grey. Returns the mesh
    (its array is ``values_2d.T``, rows along the y axis).
    """
    (xs, x_ticks, x_log), (ys, y_ticks, y_log) = map(_axis_coordinates, axis_values[:2])
    finite = values_2d[np.isfinite(values_2d)]
    top = vmax if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    mesh = ax.pcolormesh(
        _cell_edges(xs, log=x_log),
        _cell_edges(ys, log=y_log),
        np.ma.masked_invalid(values_2d.T),
        cmap=cmap,
        vmin=vmin,
        vmax=max(top, 1.0) if steps else top,
        shading="flat",
    )
    # clipped to the axes, so it cannot widen the layout; measuring every cell (log axes
    # transform each one) would cost more than the rest of the figure
    mesh.set_in_layout(False)
    mesh.set_rasterized(True)  # in a PDF or SVG an image, not a polygon per cell
    for log, ticks, axis, set_ticks, coords in (
        (x_log, x_ticks, "x", ax.set_xticks, xs),
        (y_log, y_ticks, "y", ax.set_yticks, ys),
    ):
        if log:
            log_scale(ax, axis)
        if ticks is not None:
            set_ticks(coords, ticks)
    ax.set(xlabel=axis_label(axis_names[0]), ylabel=axis_label(axis_names[1]))
    return mesh


def plane_of(
    names: Sequence[str],
    axis_values: Sequence[np.ndarray],
    values: np.ndarray,
    first: int,
    second: int,
) -> tuple[np.ndarray, str]:
    """The (first, second) plane of an N-d grid at the first value of every other axis.

    Returns the plane, shape (n_first, n_second), and a note naming the fixed axes ("" if none).
    """
    plane = np.moveaxis(values, (first, second), (0, 1))
    plane = plane[(slice(None), slice(None)) + (0,) * (plane.ndim - 2)]
    others = [d for d in range(len(names)) if d not in (first, second)]
    note = ", ".join(f"{names[d]} = {fmt(axis_values[d][0])}" for d in others)
    return plane, (f" (at {note})" if note else "")


def _draw_sweep_line(
    ax: Axes,
    name: str,
    axis_values: np.ndarray,
    values: np.ndarray,
    max_steps: int | None,
    metric: str = TTI,
) -> None:
    """A one-axis sweep: ``metric`` (the time to infeasibility) against the axis value."""
    xs, ticks, log = _axis_coordinates(axis_values)
    label, _, _ = METRICS[metric]
    ax.plot(xs, values, marker="o", markersize=3, color="C0", label=label)
    steps = metric != "reward_sum"
    if max_steps is not None and steps:
        ax.axhline(max_steps, linestyle="--", color="0.35", linewidth=1, label="horizon")
    if log:
        log_scale(ax, "x")
    if ticks is not None:
        ax.set_xticks(xs, ticks)
    if steps:
        top = np.nanmax([*values.ravel(), max_steps or 0, 1.0])
        ax.set_ylim(-FLOOR * top, HEADROOM * top)
    ax.set(xlabel=axis_label(name), ylabel=METRICS[metric][1])
    grid_lines(ax)
    outside_legend(ax)


METRICS = {  # per-cell metric: (what it is, its colour bar's label, colour map)
    TTI: ("time to infeasibility", "steps until infeasible", CMAP),
    "reward_sum": ("reward sum", "reward sum Σ r_t", matplotlib.colormaps["magma"]
                   .with_extremes(bad="0.82")),
    "time_to_unsafety": ("time to unsafety", "steps until unsafe (h < 0)",
                         matplotlib.colormaps["cividis"].with_extremes(bad="0.82")),
}  # fmt: skip


def _varies(table: Mapping[str, Sequence[str]], metric: str) -> bool:
    """Whether a metric's finite values differ between the cells."""
    values = csv_column(table, metric)
    finite = values[np.isfinite(values)]
    return bool(finite.size and finite.min() != finite.max())


def panel_metrics(
    table: Mapping[str, Sequence[str]], configured: Sequence[str] | None = None
) -> list[str]:
    """The metrics heatmap.png draws from the heatmap.csv ``table``, one panel each:
    ``configured`` (``sweep.metrics``) where the table has them; by default those of
    SWEEP_METRICS the table has that vary over the cells (a flat time-to-infeasibility map
    beside a varying reward shows the reward), or the time to infeasibility alone when none
    varies."""
    present = [m for m in METRICS if m in table]
    if configured:
        return [m for m in configured if m in present] or [TTI]
    return [m for m in present if _varies(table, m)] or [TTI]


def _draw_panel(
    fig: Any, ax: Axes, grid: tuple[list[str], list[np.ndarray], np.ndarray], metric: str,
    max_steps: int | None,
) -> str:  # fmt: skip
    """One metric's map (or line, for one axis; ``grid``: its :func:`grid_of`) into ``ax``;
    returns the note naming the fixed axes of a plane of a grid of more than two."""
    names, axis_values, values = grid
    if len(names) == 1:
        _draw_sweep_line(ax, names[0], axis_values[0], values, max_steps, metric)
        return ""
    plane, note = plane_of(names, axis_values, values, 0, 1)
    _, label, cmap = METRICS[metric]
    if metric == "reward_sum":
        finite = plane[np.isfinite(plane)]
        low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        mesh = draw_heatmap_mesh(ax, names, axis_values, plane, vmin=low,
                                 vmax=high if high > low else low + 1.0, cmap=cmap,
                                 steps=False)  # fmt: skip
    else:
        top = None if max_steps is None else max_steps + (metric == "time_to_unsafety")
        mesh = draw_heatmap_mesh(ax, names, axis_values, plane, vmax=top, cmap=cmap)
    fig.colorbar(mesh, ax=ax, label=label)
    return note


def plot_heatmap(
    heatmap_csv: Path,
    out: Path,
    *,
    title: str | None = None,
    max_steps: int | None = None,
    metrics: Sequence[str] = (TTI,),
) -> Path:
    """Paper Fig. 3: time to infeasibility (steps) over a sweep grid, and a panel of the same
    axes for each other metric of ``metrics`` (:func:`panel_metrics`).

    Two axes: a colour map with the first axis on x and the second on y, one cell per grid
    point, colour scale 0 … ``max_steps`` (a reward: its range). One axis: a line plot. More
    axes: the plane of the first two at the first value of the others (named in the title).
    Returns ``out``.
    """
    out, heatmap_csv = Path(out), Path(heatmap_csv)
    metrics = list(metrics) or [TTI]
    n = len(metrics)
    table = read_csv(heatmap_csv)
    grids = {metric: grid_of(table, heatmap_csv, metric) for metric in metrics}
    one_axis = len(grids[metrics[0]][0]) == 1
    shape = (n, 1) if one_axis else (1, n)
    size = (
        (FIGSIZE[0], FIGSIZE[1] * n * 0.75) if one_axis and n > 1 else (FIGSIZE[0] * n, FIGSIZE[1])
    )
    with png_figure(out, nrows=shape[0], ncols=shape[1], figsize=size) as (fig, axes):
        axes = np.atleast_1d(axes)
        for ax, metric in zip(axes, metrics, strict=True):
            note = _draw_panel(fig, ax, grids[metric], metric, max_steps)
            if n == 1:
                ax.set_title((title or "time to infeasibility") + note)
            else:
                ax.set_title(METRICS[metric][0] + note)
        if n > 1:
            fig.suptitle(title or "sweep")
    return out


def _flat_note(table: Mapping[str, Sequence[str]], shown: Sequence[str]) -> str:
    """The note " (T = 30 steps in every cell)" when the time to infeasibility is left out for
    being the same in every cell, else ""."""
    values = csv_column(table, TTI)
    finite = values[np.isfinite(values)]
    if TTI in shown or not finite.size or _varies(table, TTI):
        return ""  # shown, or left out because sweep.metrics did not list it: nothing to say
    return f" (T = {fmt(finite[0])} steps in every cell)"


def redraw_sweep(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """heatmap.png of a sweep directory."""
    title = run_title(metrics, exclude=metrics.get("axes") or ())
    max_steps = number(metrics.get("max_steps"), math.nan)
    sweep = read_config(run_dir).get("sweep")
    configured = sweep.get("metrics") if isinstance(sweep, dict) else None
    table = read_csv(run_dir / HEATMAP)
    shown = panel_metrics(table, configured if isinstance(configured, list) else None)
    heading = METRICS[shown[0]][0] if len(shown) == 1 else "sweep"
    heading = ", ".join(part for part in (heading, title) if part) + _flat_note(table, shown)
    return [
        plot_heatmap(
            run_dir / HEATMAP,
            run_dir / "heatmap.png",
            title=heading,
            max_steps=int(max_steps) if math.isfinite(max_steps) else None,
            metrics=shown,
        )
    ]

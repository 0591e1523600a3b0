r"""Figures and animations drawn from a run's artifacts (the paper's Figs. 2–5).

Every figure is read back from the CSV/JSON artifacts of a run, sweep or compare directory, so
``rfggd plot RUN_DIR`` (:func:`redraw`) can redraw any of them without recomputing anything.

- Fig. 2, :func:`plot_car_trajectories`: car position x(t) between the rear vehicle at t and the
  front vehicle at 1 + c t (safe gap h₁ = x − t ≥ 0, h₂ = 1 + c t − x ≥ 0 shaded); each run
  ends at its first infeasible step k, marked with an ×.
- Fig. 3, :func:`plot_heatmap`: time to infeasibility T(θ) in steps over a sweep grid, one
  cell per grid point (cell edges at the midpoints between grid values).
- Fig. 4, :func:`plot_iterates` and :func:`plot_tti_vs_iteration`: the accepted RFGGD iterates
  θ₀ → θ₁ → … over T(θ), and T(θ_k) against the iteration k.
- Fig. 5, :func:`plot_leader_follower_panels` and :func:`animate_leader_follower`: the
  leader-follower scene with the follower's field of view (the sector s_min ≤ s ≤ s_max,
  |β| ≤ FoV/2 around the heading ψ), the reward r_t, the inputs (v, ω) and the barriers h₁, h₂, h₃.

Parameters are class-K rates in 1/s (the paper normalised them by Δt; we do not). matplotlib
runs on the Agg backend; figures are rendered to memory and written atomically, and every
figure is closed, also on errors. NaN cells (e.g. the inputs of the infeasible last step) are
skipped, never fatal.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import os
import re
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, QuadMesh
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Wedge
from matplotlib.ticker import MaxNLocator

from rfggd_cli.artifacts import read_csv, write_bytes_atomic
from rfggd_cli.errors import ConfigError

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after selecting the backend

__all__ = [
    "animate_leader_follower",
    "plot_car_trajectories",
    "plot_heatmap",
    "plot_iterates",
    "plot_leader_follower_panels",
    "plot_tti_vs_iteration",
    "redraw",
]

FIGSIZE = (6.4, 4.2)  # inches, one-panel figures
PANEL_FIGSIZE = (9.6, 7.2)  # inches, the 2 x 2 leader-follower figure
DPI = 110
GIF_DPI = 72
GIF_MODE = 0o644  # like the other artifacts (mkstemp creates 0o600)
TRAIL_SECONDS = 1.0  # length of the follower's trail in the animation
SCENE_INSTANTS = 5  # FoV wedges drawn in the scene panel, per highlighted run
HEADROOM = 1.08  # y range above the largest time to infeasibility
WIDE_RATIO = 20.0  # iterates spanning more than this factor get a log axis (no map)
WIDE_SPAN = 3.0  # ... or spanning more than this many times the map's extent
GRID_LINES = 50  # at most about this many grid lines per direction in the animation
TTI = "time_to_infeasibility"
NO_ARTIFACTS = (
    "no artifacts to plot (expected heatmap.csv, trajectory.csv, iterations.csv or compare.csv)"
)

# Leader-follower geometry (DESIGN.md §5), used when a metrics.json does not record it.
DEFAULT_FOV_DEG = 60.0
DEFAULT_S_MIN = 0.3  # m
DEFAULT_S_MAX = 3.0  # m

_RC = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "legend.framealpha": 0.85,
}
_CMAP = matplotlib.colormaps["viridis"].with_extremes(bad="0.82")
_PATH_COLOUR = "crimson"
_LINE_STYLES = ("-", "--", ":")
_NON_RATE_AXES = {"dt": "s", "steps": "steps"}
_CONFIG_UNITS = {"x0": "m", "c": "m/s", "horizon": "steps", "dt": "s", "steps": "steps"}
_HORIZON_FILE = re.compile(r"^trajectory_H(-?\d+)\.csv$")


# --------------------------------------------------------------------------------------------
# Reading artifacts
# --------------------------------------------------------------------------------------------


def _float(cell: str) -> float:
    """One CSV cell as a float; empty or unparsable cells are NaN."""
    try:
        return float(cell)
    except ValueError:
        return math.nan


def _floats(cells: Sequence[str]) -> np.ndarray:
    """CSV cells as float64, shape (n,)."""
    return np.array([_float(cell) for cell in cells], dtype=float)


def _n_rows(table: Mapping[str, Sequence[str]]) -> int:
    """Number of data rows of a table read by :func:`read_csv`."""
    return len(next(iter(table.values()), []))


def _column(table: Mapping[str, Sequence[str]], name: str) -> np.ndarray:
    """A column as float64, shape (n,); all NaN when the column is absent."""
    if name in table:
        return _floats(table[name])
    return np.full(_n_rows(table), np.nan)


def _flags(table: Mapping[str, Sequence[str]], name: str, *, default: bool) -> np.ndarray:
    """A ``true``/``false`` column as bool, shape (n,); ``default`` when absent."""
    if name in table:
        return np.array([cell.strip().lower() == "true" for cell in table[name]], dtype=bool)
    return np.full(_n_rows(table), default, dtype=bool)


def _require(table: Mapping[str, Sequence[str]], names: Sequence[str], path: Path) -> None:
    """Raise ConfigError naming the columns of ``names`` that ``table`` lacks."""
    missing = [name for name in names if name not in table]
    if missing:
        found = ", ".join(table) or "none"
        raise ConfigError(f"{path}: expected column(s) {', '.join(missing)}, got columns: {found}")


def _read_metrics(run_dir: Path) -> dict[str, Any]:
    """``metrics.json`` of a directory as a dict; empty when the file does not exist."""
    path = run_dir / "metrics.json"
    if not path.is_file():
        return {}
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(metrics, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(metrics).__name__}")
    return metrics


def _number(value: Any, default: float) -> float:
    """``value`` as a finite float, else ``default`` (metrics may hold null or strings)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return default
    return number if math.isfinite(number) else default


def _fmt(value: Any) -> str:
    """A compact label for an axis or parameter value."""
    if isinstance(value, float | np.floating):
        return f"{float(value):.4g}"
    return str(value)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _save_png(fig: Figure, out: Path) -> None:
    """Render ``fig`` to PNG bytes in memory and write them to ``out`` atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out, buffer.getvalue())


@contextlib.contextmanager
def _png_figure(
    out: Path, *, nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = FIGSIZE
) -> Iterator[tuple[Figure, Any]]:
    """A new figure (and its axes) that is written to ``out`` on a clean exit; always closed."""
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained")
        try:
            yield fig, axes
            _save_png(fig, out)
        finally:
            plt.close(fig)


def _grid_lines(ax: Axes) -> None:
    """Light grid lines for a line plot."""
    ax.grid(True, alpha=0.3, linewidth=0.6)


def _colour(index: int) -> str:
    """The ``index``-th colour of the default property cycle."""
    return f"C{index % 10}"


# --------------------------------------------------------------------------------------------
# Fig. 2: car trajectories
# --------------------------------------------------------------------------------------------


def _car_run(path: Path) -> dict[str, Any]:
    """A car trajectory cut at its first infeasible step.

    Returns ``t``, ``x``, ``step`` (arrays, shape (n,)) and ``infeasible`` (row index of the
    first infeasible step, or None when the run stayed feasible).
    """
    table = read_csv(path)
    _require(table, ("t", "x"), path)
    n = _n_rows(table)
    step = _column(table, "step") if "step" in table else np.arange(n, dtype=float)
    bad = np.flatnonzero(~_flags(table, "feasible", default=True))
    infeasible = int(bad[0]) if bad.size else None
    end = n if infeasible is None else infeasible + 1
    return {
        "t": _column(table, "t")[:end],
        "x": _column(table, "x")[:end],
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
    """One trajectory x(t); its infeasible end marked with × and annotated with the step."""
    colour = _colour(index)
    k = run["infeasible"]
    if k is None:
        label = f"{label}, feasible throughout"
    ax.plot(run["t"], run["x"], color=colour, linewidth=1.6, label=label)
    if k is None:
        return
    finite = np.flatnonzero(np.isfinite(run["t"]) & np.isfinite(run["x"]))
    if not finite.size:
        return
    end = int(finite[-1])
    ax.plot(run["t"][end], run["x"][end], marker="x", color=colour, markersize=9, mew=2)
    step = run["step"][k]
    text = f"infeasible at step {int(step) if np.isfinite(step) else k}"
    ax.annotate(
        text,
        (run["t"][end], run["x"][end]),
        xytext=(-6, -14 - 11 * index),
        textcoords="offset points",
        ha="right",
        fontsize=8,
        color=colour,
    )


def plot_car_trajectories(
    traj_paths: Sequence[tuple[str, Path]], out: Path, *, c: float, title: str | None = None
) -> Path:
    """Paper Fig. 2: car position x (m) against time t (s) for one or several labelled runs.

    traj_paths: ``(label, trajectory.csv)`` pairs; c: front-vehicle speed (the front vehicle
    is at 1 + c t, the rear one at t). Each run ends at its first infeasible step, marked with
    an × and annotated "infeasible at step k". Returns ``out``.
    """
    out = Path(out)
    runs = [(label, _car_run(Path(path))) for label, path in traj_paths]
    with _png_figure(out) as (_, ax):
        _draw_car_corridor(ax, c, _car_time_span([run for _, run in runs], c))
        for index, (label, run) in enumerate(runs):
            _draw_car_run(ax, label, run, index)
        ax.set_xlim(left=0.0)
        ax.set(xlabel="time t (s)", ylabel="position x (m)", title=title or f"car, c = {c:g}")
        _grid_lines(ax)
        ax.legend(loc="upper left")
    return out


# --------------------------------------------------------------------------------------------
# Fig. 3: time-to-infeasibility heatmaps
# --------------------------------------------------------------------------------------------


def _axis_index(cells: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values of one sweep axis and each row's position among them.

    Numeric axes are sorted ascending (float array); anything else keeps the order of first
    appearance (object array of strings). Returns (values, index), index of shape (rows,).
    """
    numbers = _floats(cells)
    if np.isfinite(numbers).all():
        values, index = np.unique(numbers, return_inverse=True)
        return values, np.asarray(index).reshape(-1)
    labels = list(dict.fromkeys(cells))
    lookup = {label: i for i, label in enumerate(labels)}
    return np.array(labels, dtype=object), np.array([lookup[cell] for cell in cells], dtype=int)


def _heatmap_grid(heatmap_csv: Path) -> tuple[list[str], list[np.ndarray], np.ndarray]:
    """A sweep's ``heatmap.csv`` as a dense grid.

    The axis columns are the columns before ``time_to_infeasibility``. Returns
    ``(axis_names, axis_values, values)``: ``axis_values[d]`` holds the distinct values of axis
    d (sorted when numeric) and ``values`` has shape ``(len(axis_values[0]), ...)`` with
    ``values[i, j, ...]`` the time to infeasibility (steps) of the row whose axis 0 equals
    ``axis_values[0][i]``, axis 1 equals ``axis_values[1][j]``, …; grid points without a row
    are NaN. The row order of the file does not matter.
    """
    heatmap_csv = Path(heatmap_csv)
    table = read_csv(heatmap_csv)
    _require(table, (TTI,), heatmap_csv)
    names = list(table)[: list(table).index(TTI)]
    if not names:
        raise ConfigError(f"{heatmap_csv}: expected axis columns before {TTI}, got none")
    if _n_rows(table) == 0:
        raise ConfigError(f"{heatmap_csv}: expected at least one grid point, got none")
    axes = [_axis_index(table[name]) for name in names]
    values = np.full(tuple(len(axis_values) for axis_values, _ in axes), np.nan)
    values[tuple(index for _, index in axes)] = _column(table, TTI)
    return names, [axis_values for axis_values, _ in axes], values


def _axis_label(name: str) -> str:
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
    return bool(np.allclose(ratios, ratios[0], rtol=1e-6) and not np.allclose(steps, steps[0]))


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


def _draw_heatmap_mesh(
    ax: Axes,
    axis_names: Sequence[str],
    axis_values: Sequence[np.ndarray],
    values_2d: np.ndarray,
    *,
    vmax: float | None = None,
) -> QuadMesh:
    """Draw ``values_2d[i, j]`` (shape (n0, n1)) as a cell at (axis 0 = x_i, axis 1 = y_j).

    Colour = time to infeasibility from 0 to ``vmax`` (default: the largest value); NaN cells
    are grey. Returns the mesh (its array is ``values_2d.T``, rows along the y axis).
    """
    (xs, x_ticks, x_log), (ys, y_ticks, y_log) = map(_axis_coordinates, axis_values[:2])
    finite = values_2d[np.isfinite(values_2d)]
    top = vmax if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    mesh = ax.pcolormesh(
        _cell_edges(xs, log=x_log),
        _cell_edges(ys, log=y_log),
        np.ma.masked_invalid(values_2d.T),
        cmap=_CMAP,
        vmin=0.0,
        vmax=max(top, 1.0),
        shading="flat",
    )
    for log, ticks, set_scale, set_ticks, coords in (
        (x_log, x_ticks, ax.set_xscale, ax.set_xticks, xs),
        (y_log, y_ticks, ax.set_yscale, ax.set_yticks, ys),
    ):
        if log:
            set_scale("log")
        if ticks is not None:
            set_ticks(coords, ticks)
    ax.set(xlabel=_axis_label(axis_names[0]), ylabel=_axis_label(axis_names[1]))
    return mesh


def _plane(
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
    note = ", ".join(f"{names[d]} = {_fmt(axis_values[d][0])}" for d in others)
    return plane, (f" (at {note})" if note else "")


def _draw_sweep_line(
    ax: Axes, name: str, axis_values: np.ndarray, values: np.ndarray, max_steps: int | None
) -> None:
    """A one-axis sweep: time to infeasibility against the axis value."""
    xs, ticks, log = _axis_coordinates(axis_values)
    ax.plot(xs, values, marker="o", markersize=3, color="C0", label="time to infeasibility")
    if max_steps is not None:
        ax.axhline(max_steps, linestyle="--", color="0.35", linewidth=1, label="horizon")
    if log:
        ax.set_xscale("log")
    if ticks is not None:
        ax.set_xticks(xs, ticks)
    ax.set_ylim(bottom=0.0)
    ax.set(xlabel=_axis_label(name), ylabel="steps until infeasible")
    _grid_lines(ax)
    ax.legend(loc="best")


def plot_heatmap(
    heatmap_csv: Path, out: Path, *, title: str | None = None, max_steps: int | None = None
) -> Path:
    """Paper Fig. 3: time to infeasibility (steps) over a sweep grid.

    Two axes: a colour map with the first axis on x and the second on y, one cell per grid
    point, colour scale 0 … ``max_steps``. One axis: a line plot. More axes: the plane of the
    first two at the first value of the others (named in the title). Returns ``out``.
    """
    out = Path(out)
    names, axis_values, values = _heatmap_grid(Path(heatmap_csv))
    heading = title or "time to infeasibility"
    with _png_figure(out) as (fig, ax):
        if len(names) == 1:
            _draw_sweep_line(ax, names[0], axis_values[0], values, max_steps)
        else:
            plane, note = _plane(names, axis_values, values, 0, 1)
            heading += note
            mesh = _draw_heatmap_mesh(ax, names, axis_values, plane, vmax=max_steps)
            fig.colorbar(mesh, ax=ax, label="steps until infeasible")
        ax.set_title(heading)
    return out


# --------------------------------------------------------------------------------------------
# Fig. 4: RFGGD iterates
# --------------------------------------------------------------------------------------------


def _accepted_rows(table: Mapping[str, Sequence[str]]) -> tuple[np.ndarray, np.ndarray]:
    """Row indices of the accepted iterates in iteration order, and of the rejected candidates."""
    accepted = _flags(table, "accepted", default=True)
    iteration = _column(table, "iteration")
    rows = np.flatnonzero(accepted)
    rows = rows[np.argsort(iteration[rows], kind="stable")]
    return rows, np.flatnonzero(~accepted)


def _draw_background(
    fig: Figure, ax: Axes, heatmap_csv: Path, names: Sequence[str]
) -> QuadMesh | None:
    """The time-to-infeasibility map of the plane ``names`` behind the iterates.

    Returns the mesh, or None (and draws nothing) when the sweep does not span both parameters.
    """
    axis_names, axis_values, values = _heatmap_grid(heatmap_csv)
    if not all(name in axis_names for name in names):
        return None
    first, second = (axis_names.index(name) for name in names)
    plane, _ = _plane(axis_names, axis_values, values, first, second)
    mesh = _draw_heatmap_mesh(ax, names, [axis_values[first], axis_values[second]], plane)
    fig.colorbar(mesh, ax=ax, label="steps until infeasible")
    return mesh


def _needs_log(values: np.ndarray, reference: np.ndarray | None) -> bool:
    """Whether a log axis shows the iterates ``values`` better than a linear one.

    True when every coordinate is positive and the iterates leave the heatmap's extent
    ``reference`` (cell edges) so far that the map would fill less than 1/WIDE_SPAN of the
    axis; without a map, when the iterates span more than a factor WIDE_RATIO.
    """
    values = values[np.isfinite(values)]
    if not values.size:
        return False
    if reference is None:
        return bool((values > 0).all() and values.max() > WIDE_RATIO * values.min())
    both = np.concatenate([values, reference.reshape(-1)])
    span, map_span = np.ptp(both), np.ptp(reference)
    return bool((both > 0).all() and span > WIDE_SPAN * map_span)


def _log_wide_axes(ax: Axes, points: np.ndarray, mesh: QuadMesh | None) -> None:
    """Log-scale the axes of the iterate plane on which the iterates (shape (n, 2)) run far
    beyond the background map (RFGGD may grow the rates by orders of magnitude)."""
    edges = None if mesh is None else mesh.get_coordinates()
    for column, set_scale in ((0, ax.set_xscale), (1, ax.set_yscale)):
        reference = None if edges is None else edges[..., column]
        if _needs_log(points[:, column], reference):
            set_scale("log")


def _draw_iterate_path(ax: Axes, points: np.ndarray) -> None:
    """Accepted iterates, shape (k, 2): joined by arrows, start and end marked."""
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return
    ax.plot(
        points[:, 0], points[:, 1], "o", color=_PATH_COLOUR, markersize=3, label="accepted iterate"
    )
    for start, end in itertools.pairwise(points):
        if np.allclose(start, end):
            continue
        ax.annotate(
            "",
            xy=tuple(end),
            xytext=tuple(start),
            arrowprops={
                "arrowstyle": "-|>",
                "color": _PATH_COLOUR,
                "lw": 1.3,
                "shrinkA": 2,
                "shrinkB": 2,
                "mutation_scale": 10,
            },
        )
    ax.plot(
        *points[0],
        "o",
        markersize=8,
        markerfacecolor="white",
        markeredgecolor="k",
        label="start θ₀",
    )
    ax.plot(
        *points[-1], "*", markersize=13, markerfacecolor="gold", markeredgecolor="k", label="end"
    )


def plot_iterates(
    iterations_csv: Path,
    out: Path,
    *,
    heatmap_csv: Path | None = None,
    param_names: Sequence[str] = ("a", "b"),
    title: str | None = None,
) -> Path:
    """Paper Fig. 4(a)/(c): the accepted RFGGD iterates in the plane of the first two
    parameters, joined by arrows in the direction of the update, start and end marked, over
    the sweep's time-to-infeasibility map when ``heatmap_csv`` spans both parameters.
    Rejected candidates are small grey crosses. An axis along which the iterates run far
    beyond the map (or span more than a factor 20 without one) is log-scaled. Returns ``out``.
    """
    out, iterations_csv = Path(out), Path(iterations_csv)
    names = tuple(param_names)[:2]
    if len(names) != 2:
        raise ConfigError(f"plot_iterates: expected two parameter names, got {list(param_names)}")
    table = read_csv(iterations_csv)
    _require(table, ("iteration", *names), iterations_csv)
    points = np.column_stack([_column(table, name) for name in names])
    accepted, rejected = _accepted_rows(table)
    with _png_figure(out) as (fig, ax):
        mesh = None if heatmap_csv is None else _draw_background(fig, ax, Path(heatmap_csv), names)
        ax.plot(
            points[rejected, 0],
            points[rejected, 1],
            "x",
            color="0.55",
            markersize=4,
            label="rejected candidate",
        )
        _draw_iterate_path(ax, points[accepted])
        _log_wide_axes(ax, points, mesh)
        ax.set(
            xlabel=_axis_label(names[0]),
            ylabel=_axis_label(names[1]),
            title=title or "RFGGD iterates",
        )
        ax.legend(loc="best")
    return out


def plot_tti_vs_iteration(
    iterations_csv: Path, out: Path, *, max_steps: int | None = None, title: str | None = None
) -> Path:
    """Paper Fig. 4(b)/(d): time to infeasibility (steps) of the accepted iterate against the
    RFGGD iteration, as a step plot with markers; rejected candidates as grey crosses and a
    dashed line at ``max_steps`` ("physical limit"). Returns ``out``.
    """
    out, iterations_csv = Path(out), Path(iterations_csv)
    table = read_csv(iterations_csv)
    _require(table, ("iteration", TTI), iterations_csv)
    iteration, tti = _column(table, "iteration"), _column(table, TTI)
    accepted, rejected = _accepted_rows(table)
    keep = accepted[np.isfinite(iteration[accepted]) & np.isfinite(tti[accepted])]
    with _png_figure(out) as (_, ax):
        ax.step(
            iteration[keep],
            tti[keep],
            where="post",
            marker="o",
            markersize=4,
            color="C0",
            label="accepted iterate",
        )
        ax.plot(
            iteration[rejected],
            tti[rejected],
            "x",
            color="0.55",
            markersize=4,
            label="rejected candidate",
        )
        if max_steps is not None:
            ax.axhline(max_steps, linestyle="--", color="0.3", linewidth=1, label="physical limit")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        top = np.nanmax([*tti[keep], max_steps if max_steps is not None else np.nan, 1.0])
        ax.set_ylim(0.0, HEADROOM * top)
        ax.set(
            xlabel="RFGGD iteration",
            ylabel="time to infeasibility (steps)",
            title=title or "time to infeasibility per iteration",
        )
        _grid_lines(ax)
        ax.legend(loc="lower right")
    return out


# --------------------------------------------------------------------------------------------
# Fig. 5: leader-follower
# --------------------------------------------------------------------------------------------

_LF_STATE = ("t", "x", "y", "psi", "leader_x", "leader_y")
_LF_SERIES = ("v", "omega", "reward", "h1", "h2", "h3")


def _lf_run(path: Path) -> dict[str, np.ndarray]:
    """A leader-follower trajectory: the state and series columns as arrays, shape (n,).

    ``valid`` holds the rows whose follower and leader states are all finite.
    """
    table = read_csv(path)
    _require(table, _LF_STATE, path)
    run = {name: _column(table, name) for name in (*_LF_STATE, *_LF_SERIES)}
    state = np.column_stack([run[name] for name in _LF_STATE])
    run["valid"] = np.flatnonzero(np.isfinite(state).all(axis=1))
    return run


def _lf_runs(traj_paths: Sequence[tuple[str, Path]], caller: str) -> list[tuple[str, dict]]:
    """Read every ``(label, path)``; at least one run with a finite state is required."""
    runs = [(label, _lf_run(Path(path))) for label, path in traj_paths]
    if not runs:
        raise ConfigError(f"{caller}: expected at least one trajectory, got none")
    for (_, run), (_, path) in zip(runs, traj_paths, strict=True):
        if not run["valid"].size:
            raise ConfigError(f"{path}: expected finite follower and leader states, got none")
    return runs


def _fov_wedge(
    x: float,
    y: float,
    psi: float,
    *,
    fov_deg: float,
    s_min: float,
    s_max: float,
    colour: str,
    alpha: float,
) -> Wedge:
    """The follower's field of view: s_min ≤ s ≤ s_max within ±FoV/2 of the heading ψ (rad)."""
    heading = math.degrees(psi)
    return Wedge(
        (x, y),
        s_max,
        heading - fov_deg / 2,
        heading + fov_deg / 2,
        width=s_max - s_min,
        facecolor=colour,
        edgecolor=colour,
        alpha=alpha,
        linewidth=0.6,
    )


def _draw_scene(
    ax: Axes, runs: Sequence[tuple[str, dict]], fov_deg: float, s_min: float, s_max: float
) -> None:
    """Panel (a): leader path, follower paths, FoV wedges at a few instants of the first and
    the last run."""
    leader = runs[0][1]
    ax.plot(
        leader["leader_x"],
        leader["leader_y"],
        color="k",
        linestyle="--",
        linewidth=1,
        label="leader",
    )
    for index, (label, run) in enumerate(runs):
        ax.plot(run["x"], run["y"], color=_colour(index), linewidth=1.3, label=f"follower, {label}")
    highlighted = sorted({0, len(runs) - 1})
    for index in highlighted:
        run = runs[index][1]
        rows = run["valid"][
            np.linspace(0, run["valid"].size - 1, SCENE_INSTANTS).round().astype(int)
        ]
        for row in rows:
            ax.add_patch(
                _fov_wedge(
                    run["x"][row],
                    run["y"][row],
                    run["psi"][row],
                    fov_deg=fov_deg,
                    s_min=s_min,
                    s_max=s_max,
                    colour=_colour(index),
                    alpha=0.12,
                )
            )
            ax.plot(
                run["x"][row],
                run["y"][row],
                marker=_heading_marker(run["psi"][row]),
                color=_colour(index),
                markersize=6,
            )
            ax.plot(run["leader_x"][row], run["leader_y"][row], "o", color="k", markersize=3)
            if index == 0:
                ax.annotate(
                    f"{run['t'][row]:.1f} s",
                    (run["leader_x"][row], run["leader_y"][row]),
                    xytext=(3, 4),
                    textcoords="offset points",
                    fontsize=7,
                )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="(a) scene and field of view")
    ax.legend(loc="best")


def _heading_marker(psi: float) -> tuple[int, int, float]:
    """A triangle marker pointing along the heading ψ (rad)."""
    return (3, 0, math.degrees(psi) - 90.0)


def _draw_series(
    ax: Axes,
    runs: Sequence[tuple[str, dict]],
    columns: Sequence[str],
    names: Sequence[str],
    *,
    label_legend: bool,
) -> None:
    """Columns against time, one colour per run and one line style per column."""
    for index, (_, run) in enumerate(runs):
        for column, style in zip(columns, _LINE_STYLES, strict=False):
            ax.plot(run["t"], run[column], linestyle=style, color=_colour(index), linewidth=1.1)
    handles: list[Line2D] = []
    if label_legend:
        handles += [
            Line2D([], [], color=_colour(i), label=label) for i, (label, _) in enumerate(runs)
        ]
    if len(columns) > 1:
        handles += [
            Line2D([], [], color="0.3", linestyle=style, label=name)
            for name, style in zip(names, _LINE_STYLES, strict=False)
        ]
    if handles:
        ax.legend(handles=handles, loc="best")
    ax.set_xlabel("time t (s)")
    _grid_lines(ax)


def plot_leader_follower_panels(
    traj_paths: Sequence[tuple[str, Path]],
    out: Path,
    *,
    fov_deg: float,
    s_max: float,
    s_min: float = 0.0,
) -> Path:
    """Paper Fig. 5 as a 2 x 2 figure, one colour per labelled run.

    (a) the scene: leader path, follower paths and FoV wedges (radius ``s_max`` m, inner radius
    ``s_min`` m, angle ``fov_deg``° around the heading ψ) at a few instants of the first and the
    last run; (b) reward r_t; (c) inputs v (m/s) and ω (rad/s); (d) barriers h₁, h₂, h₃, all
    against time. Returns ``out``.
    """
    out = Path(out)
    runs = _lf_runs(traj_paths, "plot_leader_follower_panels")
    with _png_figure(out, nrows=2, ncols=2, figsize=PANEL_FIGSIZE) as (_, axes):
        _draw_scene(axes[0, 0], runs, fov_deg, s_min, s_max)
        _draw_series(axes[0, 1], runs, ("reward",), ("r",), label_legend=True)
        axes[0, 1].set(ylabel="reward r_t (smooth min of h)", title="(b) reward")
        _draw_series(axes[1, 0], runs, ("v", "omega"), ("v (m/s)", "ω (rad/s)"), label_legend=False)
        axes[1, 0].set(ylabel="v (m/s), ω (rad/s)", title="(c) inputs")
        _draw_series(
            axes[1, 1],
            runs,
            ("h1", "h2", "h3"),
            ("h₁ (s ≤ s_max)", "h₂ (s ≥ s_min)", "h₃ (field of view)"),
            label_legend=False,
        )
        axes[1, 1].set(ylabel="barrier value (normalised)", title="(d) barriers")
    return out


def _metre_grid(ax: Axes, run: dict[str, np.ndarray], margin: float) -> None:
    """Light grid lines every metre (coarser for long runs) over the run's extent.

    Drawn as one LineCollection instead of axis ticks, which cost ~10x more per frame.
    """
    xs = np.concatenate([run["x"], run["leader_x"]])
    ys = np.concatenate([run["y"], run["leader_y"]])
    (x_lo, x_hi), (y_lo, y_hi) = ((np.nanmin(v) - margin, np.nanmax(v) + margin) for v in (xs, ys))
    spacing = max(1.0, math.ceil(max(x_hi - x_lo, y_hi - y_lo) / GRID_LINES))
    lines = [
        [(gx, y_lo), (gx, y_hi)] for gx in np.arange(math.floor(x_lo), x_hi + spacing, spacing)
    ] + [[(x_lo, gy), (x_hi, gy)] for gy in np.arange(math.floor(y_lo), y_hi + spacing, spacing)]
    ax.add_collection(LineCollection(lines, colors="0.88", linewidths=0.6, zorder=0))


def _scale_bar(ax: Axes, half_width: float) -> None:
    """A 1 m scale bar in the lower left corner of a window 2 ``half_width`` metres wide."""
    length = 1.0 / (2.0 * half_width)
    ax.plot([0.05, 0.05 + length], [0.05, 0.05], transform=ax.transAxes, color="k", linewidth=2)
    ax.text(0.05 + length / 2, 0.07, "1 m", transform=ax.transAxes, ha="center", fontsize=7)


class _FollowView:
    """One subplot of the follow animation: leader dot, follower triangle, FoV wedge and trail,
    in a square window of half-width ``s_max`` (m) centred between the leader and the
    follower, with a metre grid and a 1 m scale bar instead of axis ticks."""

    def __init__(
        self,
        ax: Axes,
        label: str,
        run: dict[str, np.ndarray],
        *,
        fov_deg: float,
        s_min: float,
        s_max: float,
        colour: str,
    ) -> None:
        self.ax, self.run, self.fov_deg, self.s_max = ax, run, fov_deg, s_max
        valid = run["valid"]
        self.times = run["t"][valid]
        ax.plot(run["leader_x"], run["leader_y"], color="0.75", linestyle="--", linewidth=0.8)
        self.wedge = ax.add_patch(
            _fov_wedge(
                0.0, 0.0, 0.0, fov_deg=fov_deg, s_min=s_min, s_max=s_max, colour=colour, alpha=0.18
            )
        )
        (self.trail,) = ax.plot([], [], color=colour, linewidth=1.2)
        (self.follower,) = ax.plot([], [], marker="^", color=colour, markersize=9, linestyle="")
        (self.leader,) = ax.plot([], [], "o", color="k", markersize=5, linestyle="")
        _metre_grid(ax, run, s_max)
        _scale_bar(ax, s_max)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(label)

    def _row(self, t: float) -> int:
        """The last valid row at or before time t (the first one before the run starts)."""
        position = int(np.searchsorted(self.times, t, side="right")) - 1
        return int(self.run["valid"][min(max(position, 0), self.times.size - 1)])

    def update(self, t: float) -> None:
        """Move every artist to the state at time t (s)."""
        run, row = self.run, self._row(t)
        x, y, psi = run["x"][row], run["y"][row], run["psi"][row]
        lx, ly = run["leader_x"][row], run["leader_y"][row]
        self.wedge.set_center((x, y))
        self.wedge.set_theta1(math.degrees(psi) - self.fov_deg / 2)
        self.wedge.set_theta2(math.degrees(psi) + self.fov_deg / 2)
        since = (run["t"] >= run["t"][row] - TRAIL_SECONDS) & (np.arange(run["t"].size) <= row)
        self.trail.set_data(run["x"][since], run["y"][since])
        self.follower.set_data([x], [y])
        self.follower.set_marker(_heading_marker(psi))
        self.leader.set_data([lx], [ly])
        cx, cy = (x + lx) / 2, (y + ly) / 2
        self.ax.set_xlim(cx - self.s_max, cx + self.s_max)
        self.ax.set_ylim(cy - self.s_max, cy + self.s_max)


def _freeze_layout(fig: Figure) -> None:
    """Run the constrained layout once and keep it: laying out every frame is ~10x slower."""
    fig.canvas.draw()
    fig.set_layout_engine("none")


def _frame_times(runs: Sequence[tuple[str, dict]], frames: int) -> np.ndarray:
    """``frames`` instants spanning the longest run (fewer if the runs have fewer rows)."""
    starts = [run["t"][run["valid"][0]] for _, run in runs]
    ends = [run["t"][run["valid"][-1]] for _, run in runs]
    rows = max(run["valid"].size for _, run in runs)
    return np.linspace(min(starts), max(ends), max(1, min(frames, rows)))


def _save_gif(animation: FuncAnimation, out: Path, fps: int) -> None:
    """Save through PillowWriter into a temp file next to ``out``, then rename it over ``out``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=".tmp-", suffix=f"-{out.stem}.gif")
    os.close(fd)
    try:
        animation.save(tmp, writer=PillowWriter(fps=fps), dpi=GIF_DPI)
        os.chmod(tmp, GIF_MODE)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def animate_leader_follower(
    traj_paths: Sequence[tuple[str, Path]],
    out: Path,
    *,
    fov_deg: float,
    s_max: float,
    frames: int = 60,
    fps: int = 15,
    s_min: float = 0.0,
) -> Path:
    """A GIF of the leader-follower runs side by side (e.g. "constant (H=0)" and
    "adaptive (H=30)"): leader dot, follower triangle along its heading, FoV wedge and a
    trail of the last second, subsampled to ``frames`` frames at ``fps`` frames per second.
    Returns ``out``.
    """
    out = Path(out)
    if frames < 1 or fps < 1:
        raise ConfigError(
            f"animate_leader_follower: expected frames, fps >= 1, got {frames}, {fps}"
        )
    runs = _lf_runs(traj_paths, "animate_leader_follower")
    times = _frame_times(runs, frames)
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(
            1, len(runs), figsize=(3.6 * len(runs), 3.9), squeeze=False, layout="constrained"
        )
        try:
            views = [
                _FollowView(
                    ax, label, run, fov_deg=fov_deg, s_min=s_min, s_max=s_max, colour=_colour(index)
                )
                for index, (ax, (label, run)) in enumerate(zip(axes[0], runs, strict=True))
            ]
            caption = fig.suptitle("t = 0.00 s")
            views[0].update(float(times[0]))
            _freeze_layout(fig)

            def update(frame: int) -> None:
                for view in views:
                    view.update(times[frame])
                caption.set_text(f"t = {times[frame]:.2f} s")

            animation = FuncAnimation(
                fig, update, frames=times.size, blit=False, cache_frame_data=False
            )
            _save_gif(animation, out, fps)
        finally:
            plt.close(fig)
    return out


# --------------------------------------------------------------------------------------------
# redraw
# --------------------------------------------------------------------------------------------


def _scenario(metrics: Mapping[str, Any], trajectory_csv: Path) -> str:
    """The scenario of a run: from metrics.json, else guessed from the trajectory's columns."""
    if metrics.get("scenario"):
        return str(metrics["scenario"])
    columns = read_csv(trajectory_csv)
    if "leader_x" in columns:
        return "leader_follower"
    return "car" if "rear" in columns or "front" in columns else ""


def _title(metrics: Mapping[str, Any], *, exclude: Sequence[str] = ()) -> str:
    """ "car, c = 0.3, x₀ = 0.5": the scenario and, for the car, c and x₀ unless swept."""
    scenario = str(metrics.get("scenario") or "")
    info = metrics.get("info") or {}
    skipped = {name.rsplit(".", 1)[-1] for name in exclude}
    parts = [scenario] if scenario else []
    if scenario == "car":
        for key, symbol in (("c", "c"), ("x0", "x₀")):
            if key in info and key not in skipped and info[key] is not None:
                parts.append(f"{symbol} = {_fmt(info[key])}")
    return ", ".join(parts)


def _params_text(trajectory_csv: Path, names: Sequence[str]) -> str:
    """The run's parameters from the first row of its trajectory: "a = 3, b = 1 (1/s)"."""
    table = read_csv(trajectory_csv)
    values = [(name, _column(table, name)[:1]) for name in names if name in table]
    parts = [f"{name} = {value[0]:.3g}" for name, value in values if value.size]
    return f"{', '.join(parts)} (1/s)" if parts else ""


def _labelled(label: str, detail: str) -> str:
    """``label`` with ``detail`` after a colon, when there is one."""
    return f"{label}: {detail}" if detail else label


def _car_speed(metrics: Mapping[str, Any], trajectory_csv: Path) -> float:
    """The front vehicle's speed c: metrics info, else the trajectory's ``front`` column."""
    info = metrics.get("info") or {}
    if info.get("c") is not None:
        return _number(info["c"], 0.3)
    table = read_csv(trajectory_csv)
    t, front = _column(table, "t"), _column(table, "front")
    usable = np.isfinite(t) & np.isfinite(front) & (t > 0)
    return float(np.median((front[usable] - 1.0) / t[usable])) if usable.any() else 0.3


def _physical_limit(metrics: Mapping[str, Any]) -> int | None:
    """The largest attainable time to infeasibility: the horizon, capped by the scenario's
    ``info.max_feasible_steps`` or, for the car, ⌊1/((1 − c) Δt)⌋ (the safe gap closes)."""
    max_steps = _number(metrics.get("max_steps"), math.nan)
    if not math.isfinite(max_steps):
        return None
    limit = int(max_steps)
    info, dt = metrics.get("info") or {}, _number(metrics.get("dt"), 0.0)
    c = _number(info.get("c"), math.nan)
    if info.get("max_feasible_steps") is not None:
        limit = min(limit, int(_number(info["max_feasible_steps"], limit)))
    elif metrics.get("scenario") == "car" and dt > 0 and c < 1:
        limit = min(limit, math.floor(1.0 / ((1.0 - c) * dt) + 1e-9))
    return limit


def _param_names(metrics: Mapping[str, Any], iterations_csv: Path) -> list[str]:
    """Parameter names: metrics ``param_names``, else the columns between ``candidate`` and
    ``time_to_infeasibility`` of iterations.csv."""
    if metrics.get("param_names"):
        return [str(name) for name in metrics["param_names"]]
    columns = list(read_csv(iterations_csv))
    if "candidate" in columns and TTI in columns:
        return columns[columns.index("candidate") + 1 : columns.index(TTI)]
    return []


def _geometry(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The FoV geometry (fov_deg, s_min, s_max) from metrics info, DESIGN defaults otherwise."""
    info = metrics.get("info") or {}
    return {
        "fov_deg": _number(info.get("fov_deg"), DEFAULT_FOV_DEG),
        "s_min": _number(info.get("s_min"), DEFAULT_S_MIN),
        "s_max": _number(info.get("s_max"), DEFAULT_S_MAX),
    }


def _redraw_sweep(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """heatmap.png of a sweep directory."""
    title = _title(metrics, exclude=metrics.get("axes") or ())
    max_steps = _number(metrics.get("max_steps"), math.nan)
    return [
        plot_heatmap(
            run_dir / "heatmap.csv",
            run_dir / "heatmap.png",
            title=f"time to infeasibility, {title}" if title else None,
            max_steps=int(max_steps) if math.isfinite(max_steps) else None,
        )
    ]


def _redraw_car(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """trajectory.png of a car run (with the initial-θ run when it was recorded)."""
    names = [str(name) for name in metrics.get("param_names") or ("a", "b")]
    final, initial = run_dir / "trajectory.csv", run_dir / "trajectory_initial.csv"
    if initial.is_file():
        runs = [
            (_labelled("initial θ", _params_text(initial, names)), initial),
            (_labelled("adapted θ", _params_text(final, names)), final),
        ]
    else:
        runs = [(_labelled("θ", _params_text(final, names)), final)]
    out = run_dir / "trajectory.png"
    return [
        plot_car_trajectories(
            runs, out, c=_car_speed(metrics, final), title=_title(metrics) or None
        )
    ]


def _redraw_leader_follower(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """leader_follower.png of a leader-follower run; with ``trajectory_initial.csv`` (the same
    run with constant initial parameters) both are drawn, and follow.gif animates them side by
    side."""
    horizon = metrics.get("horizon")
    label = f"adaptive (H={horizon})" if horizon is not None else "θ"
    runs = [(label, run_dir / "trajectory.csv")]
    initial = run_dir / "trajectory_initial.csv"
    if initial.is_file():
        runs.insert(0, ("constant (H=0)", initial))
    geometry = _geometry(metrics)
    written = [plot_leader_follower_panels(runs, run_dir / "leader_follower.png", **geometry)]
    if initial.is_file():
        written.append(animate_leader_follower(runs, run_dir / "follow.gif", **geometry))
    return written


def _redraw_iterations(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """iterates.png (when there are two parameters) and tti_vs_iteration.png."""
    iterations = run_dir / "iterations.csv"
    heatmap = run_dir / "heatmap.csv"
    names = _param_names(metrics, iterations)
    title = _title(metrics)
    written = []
    if len(names) >= 2:
        written.append(
            plot_iterates(
                iterations,
                run_dir / "iterates.png",
                heatmap_csv=heatmap if heatmap.is_file() else None,
                param_names=names[:2],
                title=f"RFGGD iterates, {title}" if title else None,
            )
        )
    written.append(
        plot_tti_vs_iteration(
            iterations,
            run_dir / "tti_vs_iteration.png",
            max_steps=_physical_limit(metrics),
            title=f"time to infeasibility per iteration, {title}" if title else None,
        )
    )
    return written


def _horizon_files(run_dir: Path) -> list[tuple[int, Path]]:
    """``(h, trajectory_H<h>.csv)`` of a compare directory, by increasing h."""
    found = []
    for path in run_dir.iterdir():
        match = _HORIZON_FILE.match(path.name)
        if match and path.is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


def _redraw_compare(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """compare_panels.png of every horizon and compare_follow.gif of the smallest and largest."""
    if metrics.get("scenario") not in (None, "", "leader_follower"):
        return []  # the panels and the animation are of the leader-follower scene
    horizons = _horizon_files(run_dir)
    if not horizons:
        raise ConfigError(f"{run_dir}: compare.csv without trajectory_H<h>.csv files to plot")
    geometry = _geometry(metrics)
    panels = plot_leader_follower_panels(
        [(f"H = {h}", path) for h, path in horizons], run_dir / "compare_panels.png", **geometry
    )
    ends = [horizons[0]] if len(horizons) == 1 else [horizons[0], horizons[-1]]
    follow = [(f"constant (H={h})" if h == 0 else f"adaptive (H={h})", path) for h, path in ends]
    gif = animate_leader_follower(follow, run_dir / "compare_follow.gif", **geometry)
    return [panels, gif]


def redraw(run_dir: Path, metrics: Mapping[str, Any] | None = None) -> list[Path]:
    """(Re)draw every figure a run, sweep or compare directory supports; returns the paths.

    - ``heatmap.csv`` without ``trajectory.csv`` (a sweep): ``heatmap.png``;
    - ``trajectory.csv`` of a car run: ``trajectory.png`` (initial and adapted θ when
      ``trajectory_initial.csv`` exists); of a leader-follower run: ``leader_follower.png``;
    - ``iterations.csv``: ``iterates.png`` (over ``heatmap.csv`` if present; needs two
      parameters) and ``tti_vs_iteration.png`` (its "physical limit" is ``max_steps``, for the
      car capped at ⌊1/((1 − c) Δt)⌋ where the safe gap closes);
    - ``compare.csv``: ``compare_panels.png`` ("H = h" per ``trajectory_H<h>.csv``) and
      ``compare_follow.gif`` (smallest against largest H).

    Titles carry the scenario constants from ``metrics.json`` (car: c and x₀), or from
    ``metrics`` when given (a run draws its figures before it writes metrics.json, last). Raises
    ConfigError when the directory holds none of these files, or only a trajectory of a
    scenario without figures.
    """
    run_dir = Path(run_dir)

    def has(name: str) -> bool:
        return (run_dir / name).is_file()

    if not any(
        has(name) for name in ("heatmap.csv", "trajectory.csv", "iterations.csv", "compare.csv")
    ):
        raise ConfigError(f"{run_dir}: {NO_ARTIFACTS}")
    metrics = dict(metrics) if metrics is not None else _read_metrics(run_dir)
    written: list[Path] = []
    if has("heatmap.csv") and not has("trajectory.csv"):
        written += _redraw_sweep(run_dir, metrics)
    if has("trajectory.csv"):
        scenario = _scenario(metrics, run_dir / "trajectory.csv")
        if scenario == "car":
            written += _redraw_car(run_dir, metrics)
        elif scenario == "leader_follower":
            written += _redraw_leader_follower(run_dir, metrics)
        elif len(written) == 0 and not has("iterations.csv") and not has("compare.csv"):
            raise ConfigError(
                f"{run_dir}: no figures for the trajectory of scenario {scenario or 'unknown'!r}"
                " (known: car, leader_follower)"
            )
    if has("iterations.csv"):
        written += _redraw_iterations(run_dir, metrics)
    if has("compare.csv"):
        written += _redraw_compare(run_dir, metrics)
    return written

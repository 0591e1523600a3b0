r"""Paper Fig. 4: the accepted RFGGD iterates θ₀ → θ₁ → … over T(θ) (``iterates.png``) and
T(θ_k) against the iteration k (``tti_vs_iteration.png``), both read from ``iterations.csv``.

With global starts (``adaptation.starts``) the iterations of several starts share the file (its
``start`` column); the path drawn is that of the start the run chose (metrics ``start``), and
every other evaluated candidate (rejected ones, the unrefined starts, the iterates of the other
refined starts) is a grey cross."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from rfggd_cli.artifacts import read_csv
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.heatmap import axis_label, draw_heatmap_mesh, heatmap_grid, plane_of
from rfggd_cli.plots.read import TTI, csv_column, flags, number, require
from rfggd_cli.plots.style import (
    HEADROOM,
    grid_lines,
    legend_below,
    log_scale,
    png_figure,
    run_title,
    symlog_scale,
)
from rfggd_cli.rundir import HEATMAP, ITERATIONS

WIDE_RATIO = 20.0  # iterates spanning more than this factor get a log axis (no map)
WIDE_SPAN = 3.0  # ... or spanning more than this many times the map's extent
PATH_COLOUR = "crimson"
FLOOR = 0.04  # y range below zero in tti_vs_iteration.png, of the largest time to infeasibility


def _accepted_rows(
    table: Mapping[str, Sequence[str]], start: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Row indices of the path (the accepted iterates of global start ``start``, or every
    accepted row when ``start`` is None or the file has no ``start`` column) in iteration
    order, and of every other row (rejected candidates, other starts)."""
    on_path = flags(table, "accepted", default=True)
    if start is not None and "start" in table:
        on_path &= csv_column(table, "start") == start
    iteration = csv_column(table, "iteration")
    rows = np.flatnonzero(on_path)
    rows = rows[np.argsort(iteration[rows], kind="stable")]
    return rows, np.flatnonzero(~on_path)


def _others_label(table: Mapping[str, Sequence[str]], start: int | None) -> str:
    """Label of the grey crosses: rejected candidates, and the other starts when there are."""
    starts = csv_column(table, "start")
    if start is None or np.unique(starts[np.isfinite(starts)]).size <= 1:
        return "rejected candidate"
    return "other candidate (rejected, other starts)"


def _start_label(start: int | None) -> str:
    return "start θ₀" if not start else f"start (global start {start})"


def _draw_background(
    fig: Figure, ax: Axes, heatmap_csv: Path, names: Sequence[str]
) -> QuadMesh | None:
    """The time-to-infeasibility map of the plane ``names`` behind the iterates.

    Returns the mesh, or None (and draws nothing) when the sweep does not span both parameters.
    """
    axis_names, axis_values, values = heatmap_grid(heatmap_csv)
    if not all(name in axis_names for name in names):
        return None
    first, second = (axis_names.index(name) for name in names)
    plane, _ = plane_of(axis_names, axis_values, values, first, second)
    mesh = draw_heatmap_mesh(ax, names, [axis_values[first], axis_values[second]], plane)
    fig.colorbar(mesh, ax=ax, label="steps until infeasible")
    return mesh


def _needs_log(values: np.ndarray, reference: np.ndarray | None) -> bool:
    """Whether a log axis shows the iterates ``values`` better than a linear one.

    True when no coordinate is negative and the iterates leave the heatmap's extent
    ``reference`` (cell edges) so far that the map would fill less than 1/WIDE_SPAN of the
    axis; without a map, when the positive iterates span more than a factor WIDE_RATIO.
    (Zeros are drawn on a symmetric-log axis: :func:`_scale_axes`.)
    """
    values = values[np.isfinite(values)]
    if not values.size:
        return False
    if reference is None:
        positive = values[values > 0]
        return bool(
            (values >= 0).all() and positive.size and positive.max() > WIDE_RATIO * positive.min()
        )
    both = np.concatenate([values, reference.reshape(-1)])
    span, map_span = np.ptp(both), np.ptp(reference)
    return bool((both >= 0).all() and (both > 0).any() and span > WIDE_SPAN * map_span)


def _scale_axes(ax: Axes, points: np.ndarray, mesh: QuadMesh | None) -> None:
    """Log-scale the axes of the iterate plane on which the iterates (shape (n, 2)) run far
    beyond the background map (RFGGD may grow the rates by orders of magnitude); an axis that
    is logarithmic (so, or by the map's geometric sweep) while an iterate is 0 (RFGGD may
    shrink a rate to its lower bound, 0) is symmetric-log instead, linear below the smallest
    positive value, so that every iterate is drawn. Then widen the limits so that every point
    and its marker lies inside the frame (:func:`_pad_limits`)."""
    edges = None if mesh is None else mesh.get_coordinates()
    for column, axis in ((0, "x"), (1, "y")):
        reference = None if edges is None else edges[..., column]
        values = points[:, column][np.isfinite(points[:, column])]
        already = (ax.get_xscale() if axis == "x" else ax.get_yscale()) == "log"
        if not (already or _needs_log(points[:, column], reference)):
            continue
        both = values if reference is None else np.concatenate([values, reference.ravel()])
        if (both > 0).all():
            log_scale(ax, axis)
        elif (both >= 0).all() and (both > 0).any():
            symlog_scale(ax, axis, float(both[both > 0].min()))
    _pad_limits(ax, points)


PAD = 0.04  # of the axis span, as drawn: room for a marker at the outermost point


def _pad_limits(ax: Axes, points: np.ndarray) -> None:
    """Widen each axis's limits (as drawn, through its scale) so that the finite ``points``
    (n, 2) lie at least PAD of the span inside the frame (an end star on the paper box's edge
    was cut in half)."""
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return
    for column, axis, get, set_ in (
        (0, ax.xaxis, ax.get_xlim, ax.set_xlim),
        (1, ax.yaxis, ax.get_ylim, ax.set_ylim),
    ):
        scale = axis.get_transform()
        lo, hi = (float(v) for v in scale.transform(np.array(get(), dtype=float)))
        drawn = scale.transform(points[:, column])
        pad = PAD * (max(hi, drawn.max()) - min(lo, drawn.min()))
        new_lo, new_hi = min(lo, drawn.min() - pad), max(hi, drawn.max() + pad)
        if (new_lo, new_hi) != (lo, hi):
            inverse = scale.inverted()
            set_(*(float(v) for v in inverse.transform(np.array([new_lo, new_hi]))))


def _draw_iterate_path(ax: Axes, points: np.ndarray, start_label: str = "start θ₀") -> None:
    """Accepted iterates, shape (k, 2): joined by arrows, start and end marked."""
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return
    ax.plot(
        points[:, 0], points[:, 1], "o", color=PATH_COLOUR, markersize=3, label="accepted iterate"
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
                "color": PATH_COLOUR,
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
        label=start_label,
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
    start: int | None = None,
) -> Path:
    """Paper Fig. 4(a)/(c): the accepted RFGGD iterates in the plane of the first two
    parameters, joined by arrows in the direction of the update, start and end marked, over
    the sweep's time-to-infeasibility map when ``heatmap_csv`` spans both parameters.
    Rejected candidates are small grey crosses. An axis along which the iterates run far
    beyond the map (or span more than a factor 20 without one) is log-scaled. ``start``: the
    global start whose iterates form the path (module docstring; None: every accepted row).
    Returns ``out``.
    """
    out, iterations_csv = Path(out), Path(iterations_csv)
    names = tuple(param_names)[:2]
    if len(names) != 2:
        raise ConfigError(f"plot_iterates: expected two parameter names, got {list(param_names)}")
    table = read_csv(iterations_csv)
    require(table, ("iteration", *names), iterations_csv)
    points = np.column_stack([csv_column(table, name) for name in names])
    accepted, rejected = _accepted_rows(table, start)
    with png_figure(out) as (fig, ax):
        mesh = None if heatmap_csv is None else _draw_background(fig, ax, Path(heatmap_csv), names)
        ax.plot(
            points[rejected, 0],
            points[rejected, 1],
            "x",
            color="0.55",
            markersize=4,
            label=_others_label(table, start),
        )
        _draw_iterate_path(ax, points[accepted], _start_label(start))
        _scale_axes(ax, points, mesh)
        ax.set(
            xlabel=axis_label(names[0]),
            ylabel=axis_label(names[1]),
            title=title or "RFGGD iterates",
        )
        legend_below(ax)
    return out


def plot_tti_vs_iteration(
    iterations_csv: Path,
    out: Path,
    *,
    max_steps: int | None = None,
    title: str | None = None,
    start: int | None = None,
) -> Path:
    """Paper Fig. 4(b)/(d): time to infeasibility (steps) of the accepted iterate against the
    RFGGD iteration, as a step plot with markers; rejected candidates as grey crosses and a
    dashed line at ``max_steps`` ("physical limit"). ``start`` as in :func:`plot_iterates`.
    Returns ``out``.
    """
    out, iterations_csv = Path(out), Path(iterations_csv)
    table = read_csv(iterations_csv)
    require(table, ("iteration", TTI), iterations_csv)
    iteration, tti = csv_column(table, "iteration"), csv_column(table, TTI)
    accepted, rejected = _accepted_rows(table, start)
    keep = accepted[np.isfinite(iteration[accepted]) & np.isfinite(tti[accepted])]
    with png_figure(out) as (_, ax):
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
            label=_others_label(table, start),
        )
        if max_steps is not None:
            ax.axhline(max_steps, linestyle="--", color="0.3", linewidth=1, label="physical limit")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        top = np.nanmax([*tti[keep], max_steps if max_steps is not None else np.nan, 1.0])
        ax.set_ylim(-FLOOR * top, HEADROOM * top)  # room for the markers of T = 0
        ax.set(
            xlabel="RFGGD iteration",
            ylabel="time to infeasibility (steps)",
            title=title or "time to infeasibility per iteration",
        )
        grid_lines(ax)
        legend_below(ax)
    return out


def _physical_limit(metrics: Mapping[str, Any]) -> int | None:
    """The largest attainable time to infeasibility: the horizon, capped by the scenario's
    ``info.max_feasible_steps`` where it knows one (the car: ⌊1/((1 − c) Δt)⌋, where the safe
    gap closes)."""
    max_steps = number(metrics.get("max_steps"), math.nan)
    if not math.isfinite(max_steps):
        return None
    limit = int(max_steps)
    info = metrics.get("info") or {}
    if info.get("max_feasible_steps") is not None:
        limit = min(limit, int(number(info["max_feasible_steps"], limit)))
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


def redraw_iterates(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """iterates.png (when there are two parameters), over heatmap.csv when the run has one."""
    iterations = run_dir / ITERATIONS
    heatmap = run_dir / HEATMAP
    names = _param_names(metrics, iterations)
    if len(names) < 2:
        return []
    title = run_title(metrics)
    return [
        plot_iterates(
            iterations,
            run_dir / "iterates.png",
            heatmap_csv=heatmap if heatmap.is_file() else None,
            param_names=names[:2],
            title=f"RFGGD iterates, {title}" if title else None,
            start=_start(metrics),
        )
    ]


def redraw_tti(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """tti_vs_iteration.png."""
    title = run_title(metrics)
    return [
        plot_tti_vs_iteration(
            run_dir / ITERATIONS,
            run_dir / "tti_vs_iteration.png",
            max_steps=_physical_limit(metrics),
            title=f"time to infeasibility per iteration, {title}" if title else None,
            start=_start(metrics),
        )
    ]


def _start(metrics: Mapping[str, Any]) -> int | None:
    """The global start whose iterates form the path (metrics ``start``), if any."""
    start = metrics.get("start")
    return int(start) if isinstance(start, int | float) and math.isfinite(start) else None

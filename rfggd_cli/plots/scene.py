r"""``scene.png``: a planar system's run in its plane, with its obstacles and its goal.

Drawn for a run whose scenario has a scene (``metrics.json``'s ``info.scene``, from
``system.plane``: :mod:`rfggd_cli.control.scene`). The path (x(t), y(t)) is coloured by time
(colour bar: t in s), the initial θ's path (``trajectory_initial.csv``, where the run adapted)
dashed grey beside it; discs are obstacles (filled) or regions to stay in (dashed outline),
half-planes shade their unsafe side; the start is a circle, the end a square, a CLF's goal a
star, the first infeasible step a red cross, and with a ``heading`` state arrows show the
heading along the path. Equal axes, limits around everything drawn, the legend below the
axes (never over the path).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle, Polygon

from rfggd_cli.artifacts import read_csv
from rfggd_cli.plots.read import csv_column, flags
from rfggd_cli.plots.style import png_figure, run_title
from rfggd_cli.rundir import TRAJECTORY, TRAJECTORY_INITIAL

SCENE_FIGSIZE = (6.4, 5.4)  # inches
PAD = 0.08  # of the drawn extent, around it
ARROWS = 12  # heading arrows along the path
SCENE = "scene.png"
OBSTACLE_COLOURS = ("0.45", "C5", "C8", "C9", "C4", "C6")  # one per obstacle, in turn


def redraw_scene(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``scene.png`` of a run directory whose metrics carry a scene (else nothing)."""
    scene = scene_of_run(run_dir, metrics)
    if scene is None:
        return []
    trajectory = Path(run_dir) / TRAJECTORY
    initial = Path(run_dir) / TRAJECTORY_INITIAL
    return [plot_scene(trajectory, Path(run_dir) / SCENE, scene,
                       initial=initial if initial.is_file() else None,
                       title=run_title(metrics) or None)]  # fmt: skip


def scene_of_run(run_dir: Path, metrics: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The scene of a run (``info.scene`` of its metrics) when its trajectory has a finite
    position to draw, else None (no scene figures)."""
    info = metrics.get("info") if isinstance(metrics.get("info"), Mapping) else {}
    scene = info.get("scene") if isinstance(info, Mapping) else None
    trajectory = Path(run_dir) / TRAJECTORY
    if not isinstance(scene, Mapping) or not trajectory.is_file():
        return None
    table = read_csv(trajectory)
    if scene.get("x") not in table or scene.get("y") not in table:
        return None
    finite = np.isfinite(csv_column(table, scene["x"])) & np.isfinite(csv_column(table, scene["y"]))
    return scene if finite.any() else None


def plot_scene(
    trajectory_csv: Path, out: Path, scene: Mapping[str, Any], *, initial: Path | None = None,
    title: str | None = None,
) -> Path:  # fmt: skip
    """The figure of the module docstring; returns ``out``."""
    table = read_csv(trajectory_csv)
    x, y = csv_column(table, scene["x"]), csv_column(table, scene["y"])
    t = csv_column(table, "t")
    ok = np.isfinite(x) & np.isfinite(y)
    obstacles = scene_obstacles(scene)
    first = None
    if initial is not None:
        first = read_csv(initial)
        first = (csv_column(first, scene["x"]), csv_column(first, scene["y"]))
    lo, hi = _extent(x[ok], y[ok], first, obstacles, scene.get("goal"))
    with png_figure(out, figsize=scene_figsize(lo, hi)) as (fig, ax):
        draw_discs(ax, obstacles)
        if first is not None:
            ax.plot(*first, color="0.55", linestyle="--", linewidth=1.0, label="initial θ")
        _path(fig, ax, x[ok], y[ok], t[ok])
        _markers(ax, table, scene, x, y, ok)
        frame_plane(ax, scene, obstacles, lo, hi, title)
        fig.legend(loc="outside lower center", ncols=4, frameon=False)
    return out


def scene_obstacles(scene: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    """The scene's drawable obstacles as (name, obstacle)."""
    return [(str(o.get("name", f"barrier {k}")), o)
            for k, o in enumerate(scene.get("obstacles") or ()) if _drawable(o)]  # fmt: skip


def scene_limits(
    x: np.ndarray, y: np.ndarray, scene: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    """The corners (lo, hi) of a scene's limits around the finite path (x, y)."""
    return _extent(x, y, None, scene_obstacles(scene), scene.get("goal"))


def draw_discs(ax: Axes, obstacles: Sequence[tuple[str, Mapping[str, Any]]]) -> None:
    """The disc obstacles and the regions to stay in, each in its colour."""
    for k, (name, obstacle) in enumerate(obstacles):
        if obstacle["kind"] != "half_plane":
            _disc(ax, name, obstacle, OBSTACLE_COLOURS[k % len(OBSTACLE_COLOURS)])


def frame_plane(ax: Axes, scene: Mapping[str, Any], obstacles: Sequence[tuple[str, Any]],
                lo: np.ndarray, hi: np.ndarray, title: str | None) -> None:  # fmt: skip
    """The goal, the limits, the half-planes (shaded within them), equal axes, labels, grid."""
    goal = scene.get("goal")
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], "*", color="C2", markersize=13, label="goal (CLF)")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    for k, (name, obstacle) in enumerate(obstacles):
        if obstacle["kind"] == "half_plane":
            _half_plane(ax, name, obstacle, lo, hi, OBSTACLE_COLOURS[k % len(OBSTACLE_COLOURS)])
    ax.set_aspect("equal", adjustable="box")
    ax.set(xlabel=scene["x"], ylabel=scene["y"], title=title or "scene")
    ax.grid(True, alpha=0.3, linewidth=0.6)


def _extent(x: np.ndarray, y: np.ndarray, first: tuple | None, obstacles: list,
            goal: Any) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The corners (lo, hi) of the limits: around the paths, the discs and the goal, padded."""
    xs, ys = [x], [y]
    if first is not None:
        xs.append(first[0][np.isfinite(first[0])])
        ys.append(first[1][np.isfinite(first[1])])
    for _, obstacle in obstacles:
        if obstacle["kind"] != "half_plane":
            (cx, cy), r = obstacle["centre"], float(obstacle["radius"])
            xs.append(np.array([cx - r, cx + r]))
            ys.append(np.array([cy - r, cy + r]))
    if goal is not None:
        xs.append(np.array([goal[0]]))
        ys.append(np.array([goal[1]]))
    for candidates in ((xs, ys), (xs[:1], ys[:1])):  # everything; else the path alone
        allx, ally = np.concatenate(candidates[0]), np.concatenate(candidates[1])
        if not allx.size:
            break
        lo, hi = np.array([allx.min(), ally.min()]), np.array([allx.max(), ally.max()])
        with np.errstate(over="ignore", invalid="ignore"):
            pad = PAD * max(float((hi - lo).max()), 1e-9)
            corners = np.concatenate([lo - pad, hi + pad, hi - lo + 2 * pad])
        if np.isfinite(corners).all():
            return lo - pad, hi + pad
    return np.array([-1.0, -1.0]), np.array([1.0, 1.0])  # nothing finite to frame


def _drawable(obstacle: Mapping[str, Any]) -> bool:
    """Whether an obstacle's numbers make a shape in finite limits (a scene is data: a declared
    disc of radius 1e308 is refused here, not by the figure's renderer)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if obstacle.get("kind") == "half_plane":
            n = np.asarray(obstacle.get("normal", ()), dtype=float)
            d = float(obstacle.get("offset", np.nan))
            return n.shape == (2,) and bool(np.isfinite([*n, d]).all() and n.any())
        (cx, cy), r = obstacle["centre"], float(obstacle["radius"])
        corners = np.array([cx - r, cx + r, cy - r, cy + r, 4 * r])
        return bool(np.isfinite(corners).all() and r > 0)


def scene_figsize(lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """A width of SCENE_FIGSIZE[0] and a height that fits the plane's aspect (within bounds),
    so that the equal axes fill the figure."""
    aspect = float((hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-12))
    return SCENE_FIGSIZE[0], float(np.clip(4.6 * aspect + 1.6, 2.8, SCENE_FIGSIZE[1] * 1.4))


def _path(fig: Any, ax: Axes, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> None:
    """The path as segments coloured by time, with its colour bar."""
    points = np.column_stack([x, y])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    line = LineCollection(segments, cmap="viridis", linewidth=2.0, label="path (colour: time)")
    line.set_array(t[:-1])
    ax.add_collection(line)
    cax = ax.inset_axes((1.03, 0.0, 0.03, 1.0))  # as tall as the equal-aspect axes box
    fig.colorbar(line, cax=cax, label="time t (s)")


def _markers(ax: Axes, table: Mapping[str, Sequence[str]], scene: Mapping[str, Any],
             x: np.ndarray, y: np.ndarray, ok: np.ndarray) -> None:  # fmt: skip
    """Start, end, the first infeasible step and the heading arrows."""
    idx = np.flatnonzero(ok)
    ax.plot([x[idx[0]]], [y[idx[0]]], "o", color="k", markersize=6, label="start")
    ax.plot([x[idx[-1]]], [y[idx[-1]]], "s", color="k", markersize=6, label="end")
    bad = np.flatnonzero(~flags(table, "feasible", default=True) & ok)
    if bad.size:
        k = bad[0]
        ax.plot([x[k]], [y[k]], "x", color="C3", markersize=10, mew=2.2, label="first infeasible")
    heading = scene.get("heading")
    if heading and heading in table:
        theta = csv_column(table, heading)
        pick = idx[:: max(1, idx.size // ARROWS)]
        ax.quiver(x[pick], y[pick], np.cos(theta[pick]), np.sin(theta[pick]), color="0.25",
                  width=0.004, scale=25, label="heading")  # fmt: skip


def _disc(ax: Axes, name: str, obstacle: Mapping[str, Any], colour: str) -> None:
    """A disc obstacle (filled) or a region to stay in (dashed), in ``colour``."""
    (cx, cy), r = obstacle["centre"], float(obstacle["radius"])
    if obstacle["kind"] == "disc":
        patch = Circle((cx, cy), r, facecolor=to_rgba(colour, 0.35), edgecolor=colour,
                       linewidth=1.2, label=f"{name} (h < 0 inside)")  # fmt: skip
    else:
        patch = Circle((cx, cy), r, fill=False, edgecolor=colour, linestyle="--",
                       linewidth=1.2, label=f"{name} (stay inside)")  # fmt: skip
    ax.add_patch(patch)


def _half_plane(ax: Axes, name: str, plane: Mapping[str, Any], lo: np.ndarray,
                hi: np.ndarray, colour: str) -> None:  # fmt: skip
    """A half-plane's unsafe side nᵀp + d < 0, shaded inside the limits."""
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    unsafe = _clip(corners, np.asarray(plane["normal"], dtype=float), float(plane["offset"]))
    if unsafe.size:
        ax.add_patch(Polygon(unsafe, closed=True, facecolor=to_rgba(colour, 0.35),
                             edgecolor=colour, linewidth=1.2, label=f"{name} (h < 0)"))  # fmt: skip


def _clip(polygon: np.ndarray, n: np.ndarray, d: float) -> np.ndarray:
    """The part of a convex polygon where nᵀp + d ≤ 0 (Sutherland–Hodgman, one edge)."""
    out = []
    for p, q in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        fp, fq = n @ p + d, n @ q + d
        if fp <= 0:
            out.append(p)
        if (fp < 0) != (fq < 0) and fp != fq:
            out.append(p + (q - p) * fp / (fp - fq))
    return np.array(out)


__all__ = [
    "draw_discs",
    "frame_plane",
    "plot_scene",
    "redraw_scene",
    "scene_figsize",
    "scene_limits",
    "scene_obstacles",
    "scene_of_run",
]  # fmt: skip

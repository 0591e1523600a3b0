r"""Paper Fig. 5: the leader-follower scene, reward, inputs and barriers (``leader_follower.png``,
``compare_panels.png``) and an animation of runs side by side (``follow.gif``,
``compare_follow.gif``).

The scene shows the follower's field of view: the sector s_min ≤ s ≤ s_max, |β| ≤ FoV/2 around
the heading ψ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Wedge
from matplotlib.text import Annotation

from rfggd_cli.artifacts import read_csv
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.read import csv_column, horizon_files, number, require
from rfggd_cli.plots.style import (
    LINE_STYLES,
    RC,
    cycle_colour,
    grid_lines,
    outside_legend,
    place_clear,
    png_figure,
    save_gif,
)
from rfggd_cli.rundir import TRAJECTORY, TRAJECTORY_INITIAL

PANEL_FIGSIZE = (11.0, 7.2)  # inches, the 2 x 2 leader-follower figure
TRAIL_SECONDS = 1.0  # length of the follower's trail in the animation
SCENE_INSTANTS = 5  # FoV wedges drawn in the scene panel, per highlighted run
LABEL_DROP = 5  # points below a leader position to the top of its time label
GRID_LINES = 50  # at most about this many grid lines per direction in the animation
# geometry used when a metrics.json does not record it (the scenario's defaults)
DEFAULT_FOV_DEG = 60.0
DEFAULT_S_MIN = 0.3  # m
DEFAULT_S_MAX = 3.0  # m


_LF_STATE = ("t", "x", "y", "psi", "leader_x", "leader_y")
_LF_SERIES = ("v", "omega", "reward", "h1", "h2", "h3")


def _lf_run(path: Path) -> dict[str, np.ndarray]:
    """A leader-follower trajectory: the state and series columns as arrays, shape (n,).

    ``valid`` holds the rows whose follower and leader states are all finite.
    """
    table = read_csv(path)
    require(table, _LF_STATE, path)
    run = {name: csv_column(table, name) for name in (*_LF_STATE, *_LF_SERIES)}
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
) -> list[Annotation]:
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
        ax.plot(
            run["x"], run["y"], color=cycle_colour(index), linewidth=1.3, label=f"follower, {label}"
        )
    labels = []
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
                    colour=cycle_colour(index),
                    alpha=0.12,
                )
            )
            ax.plot(
                run["x"][row],
                run["y"][row],
                marker=_heading_marker(run["psi"][row]),
                color=cycle_colour(index),
                markersize=6,
            )
            ax.plot(run["leader_x"][row], run["leader_y"][row], "o", color="k", markersize=3)
            if index == 0:
                labels.append(
                    ax.annotate(
                        f"{run['t'][row]:.1f} s",
                        (run["leader_x"][row], run["leader_y"][row]),
                        xytext=(0, -LABEL_DROP),
                        textcoords="offset points",
                        ha="center",
                        va="top",
                        fontsize=7,
                    )
                )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="(a) scene and field of view")
    outside_legend(ax)
    return labels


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
    """Columns against time, one colour per run and one line style per column; the legend
    names the line styles, and the runs' colours too where ``label_legend`` or there are
    several runs."""
    for index, (_, run) in enumerate(runs):
        for column, style in zip(columns, LINE_STYLES, strict=False):
            ax.plot(
                run["t"], run[column], linestyle=style, color=cycle_colour(index), linewidth=1.1
            )
    handles: list[Line2D] = []
    if label_legend or len(runs) > 1:
        handles += [
            Line2D([], [], color=cycle_colour(i), label=label) for i, (label, _) in enumerate(runs)
        ]
    if len(columns) > 1:
        handles += [
            Line2D([], [], color="0.3", linestyle=style, label=name)
            for name, style in zip(names, LINE_STYLES, strict=False)
        ]
    if handles:
        outside_legend(ax, handles=handles)
    ax.set_xlabel("time t (s)")
    grid_lines(ax)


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
    with png_figure(out, nrows=2, ncols=2, figsize=PANEL_FIGSIZE) as (_, axes):
        labels = _draw_scene(axes[0, 0], runs, fov_deg, s_min, s_max)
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
        place_clear(axes[0, 0], labels)  # the time labels off the paths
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
    with plt.rc_context(RC):
        fig, axes = plt.subplots(
            1, len(runs), figsize=(3.6 * len(runs), 3.9), squeeze=False, layout="constrained"
        )
        try:
            views = [
                _FollowView(
                    ax,
                    label,
                    run,
                    fov_deg=fov_deg,
                    s_min=s_min,
                    s_max=s_max,
                    colour=cycle_colour(index),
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

            save_gif(fig, update, times.size, out, fps)
        finally:
            plt.close(fig)
    return out


def _geometry(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The FoV geometry (fov_deg, s_min, s_max) from metrics info, DESIGN defaults otherwise."""
    info = metrics.get("info") or {}
    return {
        "fov_deg": number(info.get("fov_deg"), DEFAULT_FOV_DEG),
        "s_min": number(info.get("s_min"), DEFAULT_S_MIN),
        "s_max": number(info.get("s_max"), DEFAULT_S_MAX),
    }


def _redraw_run(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """leader_follower.png of a leader-follower run; with ``trajectory_initial.csv`` (the same
    run with constant initial parameters) both are drawn, and follow.gif animates them side by
    side."""
    horizon = metrics.get("horizon")
    label = f"adaptive (H={horizon})" if horizon is not None else "θ"
    runs = [(label, run_dir / TRAJECTORY)]
    initial = run_dir / TRAJECTORY_INITIAL
    if initial.is_file():
        runs.insert(0, ("constant (H=0)", initial))
    geometry = _geometry(metrics)
    written = [plot_leader_follower_panels(runs, run_dir / "leader_follower.png", **geometry)]
    if initial.is_file():
        written.append(animate_leader_follower(runs, run_dir / "follow.gif", **geometry))
    return written


def _redraw_compare(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """compare_panels.png of every horizon and compare_follow.gif of the smallest and largest."""
    horizons = horizon_files(run_dir)
    geometry = _geometry(metrics)
    panels = plot_leader_follower_panels(
        [(f"H = {h}", path) for h, path in horizons], run_dir / "compare_panels.png", **geometry
    )
    ends = [horizons[0]] if len(horizons) == 1 else [horizons[0], horizons[-1]]
    follow = [(f"constant (H={h})" if h == 0 else f"adaptive (H={h})", path) for h, path in ends]
    gif = animate_leader_follower(follow, run_dir / "compare_follow.gif", **geometry)
    return [panels, gif]


def redraw_leader_follower(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """The leader-follower figures of a run directory (``leader_follower.png``, and
    ``follow.gif`` beside the constant-θ companion run) or of a compare directory
    (its ``trajectory_H<h>.csv``: ``compare_panels.png``, ``compare_follow.gif``)."""
    if horizon_files(run_dir):
        return _redraw_compare(run_dir, metrics)
    if (run_dir / TRAJECTORY).is_file():
        return _redraw_run(run_dir, metrics)
    return []

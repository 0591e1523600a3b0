r"""``scene.gif``: the run of ``scene.png`` as an animation, for every planar system (as the
leader-follower's ``follow.gif``).

The plane of the scene (its obstacles, half-planes and goal; :mod:`rfggd_cli.plots.scene`)
stays; the whole path is drawn faint, the robot is a dot (a triangle along its heading where
the plane has one) with a trail of the last ``TRAIL`` of the run behind it, the first
infeasible step a red cross from the frame it happens, and the caption gives the time.
``FRAMES`` instants spread over the run (fewer for a shorter one) at ``FPS`` frames per second.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from rfggd_cli.artifacts import read_csv
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.read import csv_column, flags
from rfggd_cli.plots.scene import (
    draw_discs,
    frame_plane,
    scene_figsize,
    scene_limits,
    scene_obstacles,
    scene_of_run,
)
from rfggd_cli.plots.style import RC, run_title, save_blitted_gif  # (selects the backend)
from rfggd_cli.rundir import TRAJECTORY

SCENE_GIF = "scene.gif"
FRAMES = 48
FPS = 12
TRAIL = 0.2  # of the run's duration
GIF_SCALE = 1.0  # of the scene figure's size


def redraw_scene_animation(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """``scene.gif`` of a run directory whose metrics carry a scene (else nothing)."""
    scene = scene_of_run(run_dir, metrics)
    if scene is None:
        return []
    out, trajectory = Path(run_dir) / SCENE_GIF, Path(run_dir) / TRAJECTORY
    return [animate_scene(trajectory, out, scene, title=run_title(metrics) or None)]


def frame_rows(t: np.ndarray, ok: np.ndarray, frames: int = FRAMES) -> np.ndarray:
    """The trajectory rows the frames show: ``frames`` instants evenly over the finite rows'
    times (the last finite row at or before each), the first and the last row included."""
    rows = np.flatnonzero(ok)
    times = np.linspace(t[rows[0]], t[rows[-1]], max(1, min(frames, rows.size)))
    at = np.searchsorted(t[rows], times + 1e-12 * max(1.0, abs(t[rows[-1]])), side="right") - 1
    return rows[np.clip(at, 0, rows.size - 1)]


def animate_scene(
    trajectory_csv: Path, out: Path, scene: Mapping[str, Any], *, title: str | None = None
) -> Path:
    """The animation of the module docstring; returns ``out`` (ConfigError for a trajectory
    without a finite position: nothing to animate)."""
    table = read_csv(trajectory_csv)
    x, y = csv_column(table, scene["x"]), csv_column(table, scene["y"])
    t = csv_column(table, "t")
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(t)
    if not ok.any():
        raise ConfigError(f"{trajectory_csv}: no finite position ({scene['x']}, {scene['y']})")
    heading = scene.get("heading")
    psi = csv_column(table, heading) if heading and heading in table else None
    bad = np.flatnonzero(~flags(table, "feasible", default=True) & ok)
    obstacles = scene_obstacles(scene)
    lo, hi = scene_limits(x[ok], y[ok], scene)
    rows = frame_rows(t, ok)
    trail = TRAIL * max(float(t[ok][-1] - t[ok][0]), 1e-12)
    width, height = scene_figsize(lo, hi)
    with plt.rc_context(RC):
        fig, ax = plt.subplots(figsize=(GIF_SCALE * width, GIF_SCALE * height),
                               layout="constrained")  # fmt: skip
        try:
            draw_discs(ax, obstacles)
            ax.plot(x[ok], y[ok], color="0.75", linewidth=1.0, label="path")
            (tail,) = ax.plot([], [], color="C0", linewidth=2.0, label="last part of the path")
            (robot,) = ax.plot([], [], "o", color="C0", markersize=8, label="robot")
            (cross,) = ax.plot([], [], "x", color="C3", markersize=10, mew=2.2,
                               label="first infeasible")  # fmt: skip
            frame_plane(ax, scene, obstacles, lo, hi, title)
            caption = fig.suptitle("t = 0.00 s")
            fig.canvas.draw()
            fig.set_layout_engine("none")  # laid out once: every frame has the same frame
            moving = (tail, cross, robot, caption)  # drawn in this order: the robot on top

            def update(frame: int) -> None:
                row = int(rows[frame])
                since = ok & (t >= t[row] - trail) & (np.arange(t.size) <= row)
                tail.set_data(x[since], y[since])
                robot.set_data([x[row]], [y[row]])
                if psi is not None and math.isfinite(psi[row]):
                    robot.set_marker((3, 0, math.degrees(psi[row]) - 90.0))
                failed = bad[bad <= row]
                cross.set_data(x[failed[:1]], y[failed[:1]])
                caption.set_text(f"t = {t[row]:.2f} s")

            save_blitted_gif(fig, update, rows.size, Path(out), FPS, moving)
        finally:
            plt.close(fig)
    return Path(out)


__all__ = ["FPS", "FRAMES", "SCENE_GIF", "animate_scene", "frame_rows", "redraw_scene_animation"]

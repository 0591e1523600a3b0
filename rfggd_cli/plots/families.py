r"""``rfggd plot RUN_DIR``: which figures a directory gets, as one table.

A figure family is drawn when the directory holds the artifact it reads:

============================  =========================================================
``heatmap.csv`` (a sweep)     ``heatmap.png`` (:mod:`rfggd_cli.plots.heatmap`)
``trajectory.csv``,           the scenario's own figures (its ``ScenarioSpec.figures``),
``horizons.csv``              or, for a scenario without figures of its own (or one that
                              cannot be loaded here), the generic ``trajectory.png`` and
                              ``barriers.png`` (:mod:`rfggd_cli.plots.trajectory`)
``iterations.csv``            ``iterates.png`` (two or more parameters; over
                              ``heatmap.csv`` where the run has one) and
                              ``tti_vs_iteration.png`` (:mod:`rfggd_cli.plots.iterates`)
``trajectory.csv`` with       ``bounds.png``: inputs against their bounds and the limiting
bound rows                    constraints of the failing steps (:mod:`rfggd_cli.plots.bounds`)
``best_so_far.csv``           ``best_so_far.png``: a method comparison's best objective over
                              the budget (:mod:`rfggd_cli.plots.methods`)
``robustness.csv``            ``robustness.png``: CDFs of the times to infeasibility and to
                              unsafety on Monte Carlo samples (:mod:`rfggd_cli.plots.robustness`)
``trajectory.csv`` of a       ``scene.png``: the path in the plane with the obstacles and the
scenario with a scene         goal (``system.plane``; :mod:`rfggd_cli.plots.scene`), and
                              ``scene.gif``, its animation
                              (:mod:`rfggd_cli.plots.scene_animation`)
============================  =========================================================

The scenario is read from ``metrics.json`` (or, for a directory without one, from its
``config.yaml``); titles carry the scenario constants its ``info.title`` names.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rfggd_cli.config.figures import FORMATS
from rfggd_cli.config.registry import find_scenario
from rfggd_cli.config.spec import FigureDraw
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.bounds import redraw_bounds
from rfggd_cli.plots.consistency import check_tables
from rfggd_cli.plots.heatmap import redraw_sweep
from rfggd_cli.plots.iterates import redraw_iterates, redraw_tti
from rfggd_cli.plots.methods import redraw_best_so_far
from rfggd_cli.plots.read import read_config, read_metrics
from rfggd_cli.plots.robustness import redraw_robustness
from rfggd_cli.plots.scene import redraw_scene
from rfggd_cli.plots.scene_animation import redraw_scene_animation
from rfggd_cli.plots.style import figure_formats
from rfggd_cli.plots.trajectory import redraw_generic
from rfggd_cli.rundir import (
    BEST_SO_FAR,
    COMPARE,
    HEATMAP,
    HORIZONS,
    ITERATIONS,
    ROBUSTNESS,
    TRAJECTORY,
    TRAJECTORY_INITIAL,
)

NO_ARTIFACTS = (
    "no artifacts to plot (expected heatmap.csv, trajectory.csv, iterations.csv, horizons.csv "
    "or best_so_far.csv)"
)


def _scenario_figures(run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """The scenario's own figures, or the generic ones (module docstring)."""
    draws: tuple[FigureDraw, ...] = (redraw_generic,)
    name = metrics.get("scenario") or _configured_scenario(run_dir)
    if isinstance(name, str) and name:
        try:
            spec = find_scenario(name)
        except ConfigError:
            spec = None  # e.g. a plugin not installed here: the generic figures still apply
        if spec is not None and spec.figures:
            draws = tuple(figure.draw for figure in spec.figures)
    return [path for draw in draws for path in draw(run_dir, metrics)]


def _configured_scenario(run_dir: Path) -> str | None:
    """``scenario:`` of the directory's config.yaml, if it can be read."""
    return read_config(run_dir).get("scenario")


def configured_formats(run_dir: Path) -> list[str]:
    """``figures.format`` of the directory's config.yaml (the known formats of it), else png."""
    figures = read_config(run_dir).get("figures")
    listed = figures.get("format") if isinstance(figures, dict) else None
    known = [f for f in listed if f in FORMATS] if isinstance(listed, list) else []
    return known or ["png"]


@dataclass(frozen=True)
class FigureRule:
    """A figure family drawn when ``run_dir/needs`` exists (and ``run_dir/unless`` does not);
    ``reads``: the other artifacts it draws from where they exist."""

    needs: tuple[str, ...]
    draw: FigureDraw
    unless: str | None = None
    reads: tuple[str, ...] = ()

    def applies(self, run_dir: Path) -> bool:
        present = any((run_dir / name).is_file() for name in self.needs)
        return present and not (self.unless and (run_dir / self.unless).is_file())

    def inputs(self) -> set[str]:
        """Every artifact whose presence or contents change what the rule draws."""
        return {*self.needs, *self.reads, *((self.unless,) if self.unless else ())}


SCENARIO_INPUTS = (TRAJECTORY_INITIAL,)  # read where present (besides trajectory.csv)
FIGURES = (
    FigureRule((HEATMAP,), redraw_sweep, unless=TRAJECTORY),
    FigureRule((TRAJECTORY, HORIZONS, COMPARE), _scenario_figures, reads=SCENARIO_INPUTS),
    FigureRule((ITERATIONS,), redraw_iterates, reads=(HEATMAP,)),
    FigureRule((ITERATIONS,), redraw_tti),
    FigureRule((TRAJECTORY,), redraw_bounds),
    FigureRule((BEST_SO_FAR,), redraw_best_so_far),
    FigureRule((ROBUSTNESS,), redraw_robustness),
    FigureRule((TRAJECTORY,), redraw_scene, reads=(TRAJECTORY_INITIAL,)),
    FigureRule((TRAJECTORY,), redraw_scene_animation),
)


def redraw(
    run_dir: Path,
    metrics: Mapping[str, Any] | None = None,
    formats: Sequence[str] | None = None,
) -> list[Path]:
    """(Re)draw every figure a run, sweep or compare directory supports; returns the paths
    (the PNGs and GIFs; each PNG also in the vector formats of ``formats``, default the
    directory's ``figures.format``).

    ``metrics`` replaces ``metrics.json`` (a run draws its figures before it writes
    metrics.json, last). Without it (``rfggd plot``), every table drawn is first checked
    against ``metrics.json`` (:func:`rfggd_cli.plots.consistency.check_tables`). Raises
    ConfigError when the directory holds none of the artifacts, or a table does not match.
    """
    run_dir = Path(run_dir)
    if not has_artifacts(run_dir):
        raise ConfigError(f"{run_dir}: {NO_ARTIFACTS}")
    if metrics is None:  # a redraw from disk: its tables must be those metrics.json describes
        metrics = read_metrics(run_dir)
        check_tables(run_dir, metrics)
    drawn = redraw_ready(run_dir, metrics, set(), formats=formats)
    return [path for _, paths in drawn for path in paths]


def has_artifacts(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds an artifact that some figure family needs."""
    return any((run_dir / name).is_file() for rule in FIGURES for name in rule.needs)


def redraw_ready(
    run_dir: Path,
    metrics: Mapping[str, Any] | None,
    done: set[int],
    pending: Collection[str] = (),
    formats: Sequence[str] | None = None,
) -> list[tuple[int, list[Path]]]:
    """Draw the figure families of ``FIGURES`` (by index) that apply, are not in ``done`` and
    read none of the ``pending`` artifacts (not written yet); adds them to ``done``. Returns
    ``(index, paths)`` per family drawn, in table order. A command that writes its artifacts
    over time draws in waves this way (:mod:`rfggd_cli.figure_process`): once with the
    artifacts still to come as ``pending``, once at the end with none. ``formats``: as for
    :func:`redraw`.
    """
    run_dir = Path(run_dir)
    metrics = dict(metrics) if metrics is not None else read_metrics(run_dir)
    waiting = set(pending)
    ready = [
        k
        for k, rule in enumerate(FIGURES)
        if k not in done and not rule.inputs() & waiting and rule.applies(run_dir)
    ]
    drawn = []
    with figure_formats(formats or configured_formats(run_dir)):
        for k in ready:
            drawn.append((k, FIGURES[k].draw(run_dir, metrics)))
            done.add(k)
    return drawn

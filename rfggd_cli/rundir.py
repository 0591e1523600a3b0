"""Run directories: the names of their artifacts, what a directory holds, and closing one.

The **artifact-name table** is here and only here: every module that writes or reads an
artifact of a run, sweep or compare directory names it through these constants.

A directory's life:

- :func:`rfggd_cli.outdir.claim_output_dir` locks and prepares it (creates it, or reuses it with
  ``--overwrite`` or ``--resume``) and puts the (hidden) manifest in it
  (:mod:`rfggd_cli.artifacts`); nothing but what the manifest records is rfggd's;
- ``config.yaml`` (the resolved config) is written first, then CSVs and figures;
- :func:`finish_directory` draws the figures (by a :class:`FigureDrawer`), then writes
  ``metrics.json`` **last**: its presence means the run finished;
- an interrupted run gets an ``INTERRUPTED`` marker (:func:`mark_interrupted`), so
  :func:`is_complete` is "``metrics.json`` present and no ``INTERRUPTED``".

:func:`metrics_header` is how every ``metrics.json`` begins.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Protocol

from rfggd_cli.artifacts import read_json_object, unrecord, write_json_atomic, write_text_atomic
from rfggd_cli.errors import ConfigError, RfggdError
from rfggd_cli.provenance import provenance

# -- the artifact-name table -------------------------------------------------------------------

CONFIG = "config.yaml"  # the resolved config, written first
METRICS = "metrics.json"  # written last: the directory is complete
INTERRUPTED = "INTERRUPTED"  # the marker of an interrupted command
TRAJECTORY = "trajectory.csv"  # a run's closed loop (rfggd_cli.tables)
TRAJECTORY_INITIAL = "trajectory_initial.csv"  # the same with θ₀ (adaptation, online companion)
ITERATIONS = "iterations.csv"  # an offline adaptation's candidates
HEATMAP = "heatmap.csv"  # a sweep's cells; a run's iterates background
ROBUST_ITERATIONS = "robust_iterations.csv"  # robust RFGGD's candidates
ROBUSTNESS = "robustness.csv"  # Monte Carlo samples of every labelled θ
HORIZONS = "horizons.csv"  # compare --horizons: one row per look-ahead
COMPARE = "compare.csv"  # compare --methods: one row per method and seed
BEST_SO_FAR = "best_so_far.csv"  # compare --methods: the best objective over the budget
COMPARE_TABLE = "compare.md"  # compare --methods: the printed table
CHUNKS = "chunks"  # a sweep's chunk store (rfggd_cli.chunks)
ROBUSTNESS_CHUNKS = "robustness_chunks"  # the Monte Carlo chunk store of a run
LOCK = ".rfggd-lock"  # held by the command writing the directory (rfggd_cli.dirlock)


def trajectory_at_horizon(horizon: int) -> str:
    """The trajectory of compare --horizons' look-ahead H: ``trajectory_H<H>.csv``."""
    return f"trajectory_H{horizon}.csv"


# a directory holding any of these holds a run (prepare_output_dir refuses it without a flag)
RUN_MARKERS = (CONFIG, METRICS, HEATMAP, TRAJECTORY, CHUNKS)
# what a run writes after its first figures: the figures that read them wait for them
RUN_LATER_ARTIFACTS = (HEATMAP, ROBUST_ITERATIONS, ROBUSTNESS)
# what only a run or a compare directory holds (a sweep directory without a plan is none)
NOT_A_SWEEP = (TRAJECTORY, COMPARE, HORIZONS, METRICS, HEATMAP)
# the figures rfggd draws into a directory (rfggd_cli.plots; a scenario's own figures are named
# by its ScenarioSpec.figures): with the files of the table above, the names a command may write
FIGURE_FILES = (
    "trajectory.png",
    "barriers.png",
    "bounds.png",
    "heatmap.png",
    "iterates.png",
    "tti_vs_iteration.png",
    "best_so_far.png",
    "robustness.png",
    "leader_follower.png",
    "follow.gif",
    "compare_panels.png",
    "compare_follow.gif",
    "scene.png",
    "scene.gif",
)
# each PNG figure also as vector graphics, where figures.format asks (rfggd_cli.config.figures)
VECTOR_FIGURE_FILES = tuple(
    f"{name.removesuffix('.png')}.{kind}"
    for name in FIGURE_FILES
    if name.endswith(".png")
    for kind in ("pdf", "svg")
)
REPORT = "report.html"  # the directory's page, `rfggd report` (rfggd_cli.report)
REPORT_GENERATOR = '<meta name="generator" content="rfggd report">'  # in every page it writes
WRITTEN_FILES = (
    CONFIG, METRICS, INTERRUPTED, TRAJECTORY, TRAJECTORY_INITIAL, ITERATIONS, HEATMAP,
    ROBUST_ITERATIONS, ROBUSTNESS, HORIZONS, COMPARE, BEST_SO_FAR, COMPARE_TABLE, *FIGURE_FILES,
    *VECTOR_FIGURE_FILES, REPORT,
)  # fmt: skip
CHUNK_STORES = (CHUNKS, ROBUSTNESS_CHUNKS)  # the directories rfggd writes (rfggd_cli.chunks)


def held_work(path: Path) -> str | None:
    """What a directory holds, in words: ``a sweep`` (its chunk store, or ``kind: sweep`` in
    metrics.json), ``a comparison`` (compare.csv, horizons.csv, best_so_far.csv, or ``kind:
    compare``), ``a run`` (trajectory.csv, or a metrics.json of no kind), or None (nothing of
    these yet: an empty directory, or one interrupted before its first table)."""
    kind = (read_json_object(path / METRICS) or {}).get("kind")
    if kind == "sweep" or (path / CHUNKS).is_dir():
        return "a sweep"
    if kind == "compare" or any(
        (path / name).exists() for name in (COMPARE, HORIZONS, BEST_SO_FAR)
    ):
        return "a comparison"
    if (path / TRAJECTORY).exists() or (path / METRICS).exists():
        return "a run"
    return None


def is_own_report(path: Path) -> bool:
    """Whether ``path`` is a page ``rfggd report`` wrote: a file whose head has its generator
    tag (a file of the user's of that name is not)."""
    try:
        with Path(path).open("rb") as handle:
            head = handle.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    return Path(path).is_file() and REPORT_GENERATOR in head


def mark_interrupted(path: str | Path, reason: str = "interrupted") -> None:
    """Write the ``INTERRUPTED`` marker (reason, on one line, and UTC time) into a run
    directory: the command ended before the directory was complete (Ctrl-C, or a failure)."""
    stamp = datetime.now(timezone.utc).isoformat(timespec="seconds")
    write_text_atomic(Path(path) / INTERRUPTED, f"{' '.join(reason.split())}\n{stamp}\n")


def interruption(path: Path) -> str | None:
    """The reason in a directory's ``INTERRUPTED`` marker (None without one)."""
    try:
        lines = (path / INTERRUPTED).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError):
        return "unreadable marker"
    return lines[0] if lines and lines[0] else "no reason given"


def is_complete(path: str | Path) -> bool:
    """True if the run directory has ``metrics.json`` and no ``INTERRUPTED`` marker."""
    path = Path(path)
    return (path / METRICS).is_file() and not (path / INTERRUPTED).exists()


def default_output_dir(
    config_path: str | Path,
    command: str,
    root: str | Path = "runs",
    *,
    now: datetime | None = None,
) -> Path:
    """``<root>/<config stem>-<command>-<YYYYmmdd-HHMMSS>``, with ``-2``, ``-3``... appended
    if that already exists. The directory is not created."""
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{Path(config_path).stem}-{command}-{stamp}"
    candidate, number = base, 1
    while os.path.lexists(candidate):  # (no OSError for a name too long: prepare says so)
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate


# -- closing a directory ---------------------------------------------------------------------


class FigureDrawer(Protocol):
    """Who draws a directory's figures (:mod:`rfggd_cli.figure_process`: in this process, or by
    the command's figure process). ``early``: the figures that read none of ``pending`` (the
    artifacts still to come) may be drawn now; ``final``: every figure, returning the paths."""

    def early(self, run_dir: Path, metrics: Mapping[str, Any], pending: Sequence[str]) -> None: ...

    def final(self, run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]: ...


def finish_directory(
    out_dir: Path, metrics: dict[str, Any], start: float, figures: FigureDrawer
) -> list[Path]:
    """Close a run/sweep/compare directory: ``wall_seconds`` (computation and CSVs, up to now,
    from the ``time.perf_counter()`` value ``start``) and ``provenance``
    (:mod:`rfggd_cli.provenance`), the figures, then ``metrics.json``, the
    ``INTERRUPTED`` marker of a resumed directory dropped just before it.

    A failure while the figures are drawn (in the figure process or here) leaves the directory
    marked ``INTERRUPTED`` with the failure as its reason, so that ``--resume`` and ``rfggd
    plot`` know it is incomplete; bad input (ConfigError) is raised as it is, any other error as
    an RfggdError naming the directory (one line, exit 1).
    """
    metrics["wall_seconds"] = time.perf_counter() - start
    metrics["provenance"] = provenance(start)
    try:
        drawn = figures.final(out_dir, metrics)
    except ConfigError as exc:
        mark_interrupted(out_dir, f"failed while drawing the figures: {'; '.join(exc.problems)}")
        raise
    except Exception as exc:
        failure = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        mark_interrupted(out_dir, f"failed while drawing the figures: {failure}")
        raise RfggdError(
            f"{out_dir}: drawing the figures failed ({failure}); the directory is marked "
            "INTERRUPTED"
        ) from exc
    except BaseException:
        mark_interrupted(out_dir, "interrupted while drawing the figures")
        raise
    (out_dir / INTERRUPTED).unlink(missing_ok=True)
    unrecord(out_dir, INTERRUPTED)  # the resumed directory's manifest lists what it holds
    write_json_atomic(out_dir / METRICS, metrics)
    return [*drawn, out_dir / METRICS]


def metrics_header(scenario: str, dt: float, steps: int, *, kind: str | None = None) -> dict:
    """How every metrics.json begins: the scenario, the kind of directory (``sweep``,
    ``compare``; none for a run), ``status: complete``, the Euler step and the horizon."""
    head: dict[str, Any] = {"scenario": scenario}
    if kind is not None:
        head["kind"] = kind
    return head | {"status": "complete", "dt": dt, "max_steps": steps}


__all__ = [
    "BEST_SO_FAR",
    "CHUNKS",
    "CHUNK_STORES",
    "COMPARE",
    "COMPARE_TABLE",
    "CONFIG",
    "FIGURE_FILES",
    "HEATMAP",
    "HORIZONS",
    "INTERRUPTED",
    "ITERATIONS",
    "LOCK",
    "METRICS",
    "NOT_A_SWEEP",
    "REPORT",
    "REPORT_GENERATOR",
    "ROBUSTNESS",
    "ROBUSTNESS_CHUNKS",
    "ROBUST_ITERATIONS",
    "RUN_LATER_ARTIFACTS",
    "RUN_MARKERS",
    "TRAJECTORY",
    "TRAJECTORY_INITIAL",
    "VECTOR_FIGURE_FILES",
    "WRITTEN_FILES",
    "FigureDrawer",
    "default_output_dir",
    "finish_directory",
    "held_work",
    "interruption",
    "is_complete",
    "is_own_report",
    "mark_interrupted",
    "metrics_header",
    "trajectory_at_horizon",
]

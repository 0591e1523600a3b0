"""A directory's artifacts as the data of its report page (:class:`Page`).

Nothing here computes results: every number is read from ``metrics.json``, the CSV tables and
``config.yaml`` as rfggd wrote them; figures are the files themselves, base64-encoded.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rfggd_cli.artifacts import read_csv
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.read import read_config, read_metrics
from rfggd_cli.rundir import CONFIG, FIGURE_FILES, interruption

MAX_ROWS = 20  # rows of each CSV table shown on the page (the file has them all)
MAX_LIST = 12  # a metric that is a list longer than this is left to metrics.json
MAX_FIGURE_BYTES = 40 * 2**20  # a figure file larger than this is linked, not embedded
MIME = {".png": "image/png", ".gif": "image/gif"}
SHOWN_FIRST = ("scene.png", "scene.gif", "heatmap.png", "iterates.png", "leader_follower.png",
               "compare_panels.png", "best_so_far.png", "robustness.png")  # fmt: skip


@dataclass(frozen=True)
class Figure:
    """A figure file: its name, MIME type, contents (base64; "" when too large to embed) and
    the names of its vector versions beside it."""

    name: str
    mime: str
    data: str
    vectors: tuple[str, ...] = ()


@dataclass(frozen=True)
class Table:
    """The head of a CSV table: its file name, columns, the first rows, and the row count."""

    name: str
    columns: list[str]
    rows: list[list[str]]
    total: int
    problem: str = ""  # why the file could not be read as a table ("" when it could)


@dataclass
class Page:
    """What the report page of one directory shows (module docstring of :mod:`rfggd_cli.report`)."""

    directory: Path
    kind: str  # run, sweep or compare, with "(robustness)" for a run with Monte Carlo samples
    title: str
    status: str  # "complete", or "incomplete: <the INTERRUPTED reason>"
    summary: list[tuple[str, str]] = field(default_factory=list)
    provenance: list[tuple[str, str]] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    config: str = ""

    @property
    def thumbnail(self) -> Figure | None:
        """The first embedded figure (the index page shows it), or None."""
        return next((figure for figure in self.figures if figure.data), None)


def _text(value: Any) -> str:
    """A metric value as text: floats to 6 significant digits (metrics.json has them all),
    lists and mappings joined."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} = {_text(v)}" for k, v in value.items())
    if isinstance(value, list):
        return ", ".join(_text(v) for v in value)
    return str(value)


def _shown(value: Any) -> bool:
    """Whether a metric fits a summary row: a scalar, a short list or a dict of scalars."""
    scalar = (str, int, float, bool, type(None))
    if isinstance(value, scalar):
        return True
    if isinstance(value, list):
        return len(value) <= MAX_LIST and all(isinstance(v, scalar) for v in value)
    if isinstance(value, Mapping):
        return len(value) <= MAX_LIST and all(isinstance(v, scalar) for v in value.values())
    return False


def _config_text(directory: Path) -> str:
    """config.yaml as written ("" if it cannot be read)."""
    try:
        return (directory / CONFIG).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return ""


def _provenance(metrics: Mapping[str, Any], config: Mapping[str, Any]) -> list[tuple[str, str]]:
    made = metrics.get("provenance") if isinstance(metrics.get("provenance"), Mapping) else {}
    uncertainty = config.get("uncertainty") if isinstance(config.get("uncertainty"), dict) else {}
    seeds = [f"seed = {config['seed']}"] if "seed" in config else []
    if "seed" in uncertainty:
        seeds.append(f"uncertainty.seed = {uncertainty['seed']}")
    wall = metrics.get("wall_seconds")
    rows = [
        ("rfggd version", made.get("rfggd")),
        ("command", made.get("command") or "(called from Python)" if made else None),
        ("seeds", ", ".join(seeds) or None),
        ("started (UTC)", made.get("started")),
        ("wall time", f"{wall:.3f} s" if isinstance(wall, (int, float)) else None),
        ("machine", ", ".join(str(made[k]) for k in ("host", "platform") if made.get(k)) or None),
        ("Python", made.get("python")),
        ("CPUs", made.get("cpus")),
    ]
    return [(key, _text(value)) for key, value in rows if value is not None]


def _figures(directory: Path) -> list[Figure]:
    """The PNG and GIF figures of the directory: rfggd's (the overview ones of SHOWN_FIRST
    first), then the scenario's own (any other PNG or GIF), each with its PDF and SVG files
    where present."""
    first = [name for name in SHOWN_FIRST if name in FIGURE_FILES]
    known = [directory / name for name in (*first, *(n for n in FIGURE_FILES if n not in first))]
    others = sorted(p for p in directory.iterdir() if p.suffix in MIME and p not in known)
    out = []
    for path in [*known, *others]:
        if not path.is_file() or path.name.startswith("."):
            continue
        vectors = tuple(
            path.with_suffix(s).name
            for s in (".pdf", ".svg")
            if path.suffix == ".png" and path.with_suffix(s).is_file()
        )
        size = path.stat().st_size
        data = (
            base64.b64encode(path.read_bytes()).decode("ascii") if size <= MAX_FIGURE_BYTES else ""
        )
        out.append(Figure(path.name, MIME[path.suffix], data, vectors))
    return out


TABLE_ORDER = ("trajectory.csv", "trajectory_initial.csv", "iterations.csv", "heatmap.csv",
               "robustness.csv", "compare.csv", "horizons.csv", "best_so_far.csv")  # fmt: skip


def _tables(directory: Path) -> list[Table]:
    """The head of every CSV table of the directory (the known ones first)."""
    paths = sorted(
        (p for p in directory.glob("*.csv") if p.is_file()),
        key=lambda p: (TABLE_ORDER.index(p.name) if p.name in TABLE_ORDER else len(TABLE_ORDER),
                       p.name),
    )  # fmt: skip
    out = []
    for path in paths:
        try:
            table = read_csv(path)
        except ConfigError as exc:  # e.g. a file of the user's that is not rfggd's CSV
            out.append(Table(path.name, [], [], 0, "; ".join(exc.problems)))
            continue
        columns = list(table)
        total = len(table[columns[0]]) if columns else 0
        rows = [[table[c][i] for c in columns] for i in range(min(total, MAX_ROWS))]
        out.append(Table(path.name, columns, rows, total))
    return out


def collect(directory: Path) -> Page:
    """The page of one directory. ConfigError (one line) when it is not a directory rfggd
    wrote: neither a metrics.json nor a config.yaml beside a table."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ConfigError(f"{directory}: no such directory" if not directory.exists() else
                          f"{directory}: is not a directory")  # fmt: skip
    metrics = read_metrics(directory)
    config_text, config = _config_text(directory), read_config(directory)
    if not metrics and not (config and any(directory.glob("*.csv"))):
        raise ConfigError(f"{directory}: not a run, sweep or compare directory (no metrics.json)")
    kind = str(metrics.get("kind") or "run")
    if kind == "run" and (directory / "robustness.csv").is_file():
        kind = "run (robustness)"
    info = metrics.get("info") if isinstance(metrics.get("info"), Mapping) else {}
    scenario = str(info.get("name") or metrics.get("scenario") or config.get("scenario") or "")
    reason = interruption(directory)
    summary = [
        (key, _text(value))
        for key, value in metrics.items()
        if key not in ("provenance", "wall_seconds", "info") and _shown(value)
    ]
    return Page(
        directory=directory,
        kind=kind,
        title=f"{scenario} {kind}".strip(),
        status="complete" if reason is None else f"incomplete: {reason}",
        summary=summary,
        provenance=_provenance(metrics, config),
        figures=_figures(directory),
        tables=_tables(directory),
        config=config_text,
    )


__all__ = ["Figure", "Page", "Table", "collect"]

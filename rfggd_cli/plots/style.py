r"""What every figure shares: style, reading artifacts back, writing PNG and GIF files atomically.

Every figure is read back from the CSV/JSON artifacts of a run, sweep or compare directory, so
``rfggd plot RUN_DIR`` can redraw any of them without recomputing anything. Parameters are
class-K rates in 1/s (the paper normalised them by Δt; we do not). matplotlib runs on the Agg
backend; figures are rendered to memory and written atomically, and every figure is closed,
also on errors. NaN cells (e.g. the inputs of the infeasible last step) are skipped, never fatal.

What a figure drew is kept as plain data: every PNG written through :func:`png_figure` and every
GIF written through :func:`save_gif` is described by :func:`describe_figure` right after it is
rendered (a GIF once per frame), and :func:`drawn` returns that description by output path, so
tests compare the drawn lines, markers, meshes, wedges, labels and units with the artifacts they
came from. The record is per process and describes the file this process last wrote to the
path: it is replaced when the path is drawn again, a failed redraw (which writes nothing)
leaves it, and a file removed or changed since is reported, never described by a stale
record. At most ``MAX_DRAWN`` figures are kept (the oldest is dropped first). The records live
in :mod:`rfggd_cli.figure_records`, which does not import matplotlib.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.axes import Axes
from matplotlib.collections import Collection, LineCollection, QuadMesh
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Wedge
from matplotlib.text import Annotation, Text
from matplotlib.ticker import FixedLocator, LogFormatterSciNotation

from rfggd_cli.artifacts import read_csv, record_artifact, write_bytes_atomic
from rfggd_cli.errors import ConfigError
from rfggd_cli.figure_records import drawn as drawn
from rfggd_cli.figure_records import record as _record

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after selecting the backend

FIGSIZE = (6.4, 4.2)  # inches, one-panel figures
DPI = 110
GIF_DPI = 72
GIF_MODE = 0o644  # like the other artifacts (mkstemp creates 0o600)
HEADROOM = 1.08  # y range above the largest time to infeasibility
TTI = "time_to_infeasibility"
_HORIZON_FILE = re.compile(r"^trajectory_H(-?\d+)\.csv$")

RC = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "legend.framealpha": 0.85,
}
LINE_STYLES = ("-", "--", ":")

# --------------------------------------------------------------------------------------------
# Reading artifacts
# --------------------------------------------------------------------------------------------


def as_float(cell: str) -> float:
    """One CSV cell as a float; empty or unparsable cells are NaN."""
    try:
        return float(cell)
    except ValueError:
        return math.nan


def floats(cells: Sequence[str]) -> np.ndarray:
    """CSV cells as float64, shape (n,)."""
    return np.array([as_float(cell) for cell in cells], dtype=float)


def n_rows(table: Mapping[str, Sequence[str]]) -> int:
    """Number of data rows of a table read by :func:`read_csv`."""
    return len(next(iter(table.values()), []))


def csv_column(table: Mapping[str, Sequence[str]], name: str) -> np.ndarray:
    """A column as float64, shape (n,); all NaN when the column is absent."""
    if name in table:
        return floats(table[name])
    return np.full(n_rows(table), np.nan)


def flags(table: Mapping[str, Sequence[str]], name: str, *, default: bool) -> np.ndarray:
    """A ``true``/``false`` column as bool, shape (n,); ``default`` when absent."""
    if name in table:
        return np.array([cell.strip().lower() == "true" for cell in table[name]], dtype=bool)
    return np.full(n_rows(table), default, dtype=bool)


def require(table: Mapping[str, Sequence[str]], names: Sequence[str], path: Path) -> None:
    """Raise ConfigError naming the columns of ``names`` that ``table`` lacks."""
    missing = [name for name in names if name not in table]
    if missing:
        found = ", ".join(table) or "none"
        raise ConfigError(f"{path}: expected column(s) {', '.join(missing)}, got columns: {found}")


def read_metrics(run_dir: Path) -> dict[str, Any]:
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


def number(value: Any, default: float) -> float:
    """``value`` as a finite float, else ``default`` (metrics may hold null or strings)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return default
    return out if math.isfinite(out) else default


def fmt(value: Any) -> str:
    """A compact label for an axis or parameter value."""
    if isinstance(value, float | np.floating):
        return f"{float(value):.4g}"
    return str(value)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def save_png(fig: Figure, out: Path) -> None:
    """Render ``fig`` to PNG bytes in memory and write them to ``out`` atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out, buffer.getvalue())


@contextlib.contextmanager
def png_figure(
    out: Path, *, nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = FIGSIZE
) -> Iterator[tuple[Figure, Any]]:
    """A new figure (and its axes) that is written to ``out`` on a clean exit; always closed.

    What it drew is recorded for :func:`drawn` once the file is written.
    """
    with plt.rc_context(RC):
        fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained")
        try:
            yield fig, axes
            save_png(fig, out)
            _record(out, {"kind": "png", "dpi": DPI, **describe_figure(fig)})
        finally:
            plt.close(fig)


# matplotlib's log-axis labels, "$\\mathdefault{10^{-1}}$" or "$\\mathdefault{2\\times10^{1}}$"
_MATH_POWER = re.compile(r"^\$\\mathdefault\{(-?)(?:([^{}]+?)\\times)?([^{}^]+)\^\{(-?\d+)\}\}\$$")
_MATH_TEXT = re.compile(r"^\$\\mathdefault\{([^{}$\\]*)\}\$$")
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def plain_power_label(text: str) -> str:
    """A log-axis label of matplotlib's mathtext form as plain text: "10⁻¹", "2×10¹", "0.5";
    any other text unchanged."""
    power = _MATH_POWER.match(text)
    if power:
        sign, coeff, base, exponent = power.groups()
        return f"{sign}{coeff + '×' if coeff else ''}{base}{exponent.translate(_SUPERSCRIPT)}"
    plain = _MATH_TEXT.match(text)
    return plain.group(1) if plain else text


class PlainLogFormatter(LogFormatterSciNotation):
    """matplotlib's log-axis labels (the same ticks labelled) as plain text, 10⁻¹ for
    $10^{-1}$: no mathtext, whose parser takes ~0.1–0.2 s to build in a fresh process."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        return plain_power_label(super().__call__(x, pos))


def log_scale(ax: Axes, axis: str) -> None:
    """Log-scale ``ax``'s ``axis`` ("x" or "y"), labelled by :class:`PlainLogFormatter`
    (major and minor ticks, as matplotlib's own log scale labels them)."""
    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_formatter(PlainLogFormatter(10.0))
    target.set_minor_formatter(PlainLogFormatter(10.0, labelOnlyBase=False))


def grid_lines(ax: Axes) -> None:
    """Light grid lines for a line plot."""
    ax.grid(True, alpha=0.3, linewidth=0.6)


def cycle_colour(index: int) -> str:
    """The ``index``-th colour of the default property cycle."""
    return f"C{index % 10}"


def run_title(metrics: Mapping[str, Any], *, exclude: Sequence[str] = ()) -> str:
    """ "car, c = 0.3, x₀ = 0.5": the scenario (``info.name`` if it has one) and the constants
    its ``info.title`` names (``{info key: symbol}``), except those a sweep varies
    (``exclude``: axis names)."""
    info = metrics.get("info") or {}
    scenario = str(info.get("name") or metrics.get("scenario") or "")
    skipped = {name.rsplit(".", 1)[-1] for name in exclude}
    parts = [scenario] if scenario else []
    symbols = info.get("title") if isinstance(info.get("title"), Mapping) else {}
    for key, symbol in symbols.items():
        if key in info and key not in skipped and info[key] is not None:
            parts.append(f"{symbol} = {fmt(info[key])}")
    return ", ".join(parts)


def params_text(trajectory_csv: Path, names: Sequence[str]) -> str:
    """The run's parameters from the first row of its trajectory: "a = 3, b = 1 (1/s)"."""
    table = read_csv(trajectory_csv)
    values = [(name, csv_column(table, name)[:1]) for name in names if name in table]
    parts = [f"{name} = {value[0]:.3g}" for name, value in values if value.size]
    return f"{', '.join(parts)} (1/s)" if parts else ""


def labelled(label: str, detail: str) -> str:
    """``label`` with ``detail`` after a colon, when there is one."""
    return f"{label}: {detail}" if detail else label


class _RecordingWriter(PillowWriter):
    """PillowWriter that also describes every frame it grabs (:func:`describe_figure`)."""

    def __init__(self, fps: int) -> None:
        super().__init__(fps=fps)
        self.drawn_frames: list[dict[str, Any]] = []

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        super().grab_frame(**savefig_kwargs)
        self.drawn_frames.append(describe_figure(self.fig))


def save_gif(
    fig: Figure, update: Callable[[int], object], frames: int, out: Path, fps: int
) -> None:
    """Draw ``frames`` frames of ``fig`` (``update(i)`` sets frame i up) into a GIF at ``fps``
    through PillowWriter, in a temp file next to ``out``, then rename it over ``out``.

    Each frame is rendered once, by the writer, at GIF_DPI, opaque and untrimmed whatever the
    rc says (``savefig.transparent`` and ``savefig.bbox`` off). With matplotlib's defaults the
    file has the bytes of a ``FuncAnimation`` saved with this writer, which redrew the canvas
    after every update besides and so rendered each frame twice (the follow GIF of a
    leader-follower run: 2.5 s, of which 0.5 s went to the extra draws). What each frame drew
    is recorded for :func:`drawn` (``frames``, one description per frame).
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=".tmp-", suffix=f"-{out.stem}.gif")
    os.close(fd)
    writer = _RecordingWriter(fps)
    try:
        with matplotlib.rc_context({"savefig.bbox": None, "savefig.transparent": False}):
            writer.setup(fig, tmp, GIF_DPI)
            for frame in range(frames):
                update(frame)
                writer.grab_frame()
            writer.finish()  # not on an error: the error is the update's, the file is removed
        os.chmod(tmp, GIF_MODE)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    record_artifact(out)
    _record(out, {"kind": "gif", "dpi": GIF_DPI, "fps": fps, "frames": writer.drawn_frames})


def horizon_files(run_dir: Path) -> list[tuple[int, Path]]:
    """``(h, trajectory_H<h>.csv)`` of a compare directory, by increasing h."""
    found = []
    for path in run_dir.iterdir():
        match = _HORIZON_FILE.match(path.name)
        if match and path.is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


def describe_figure(fig: Figure) -> dict[str, Any]:
    """The plain data of a rendered figure: size (inches), suptitle and every axes."""
    return {
        "size": tuple(float(v) for v in fig.get_size_inches()),
        "suptitle": fig.get_suptitle() or None,
        "axes": [describe_axes(ax) for ax in fig.axes],
    }


def describe_axes(ax: Axes) -> dict[str, Any]:
    """One axes as plain data.

    ``title``, ``xlabel``, ``ylabel``, ``xscale``, ``yscale``, ``xlim``, ``ylim`` (as drawn);
    ``xticks``/``yticks`` (``{"values", "labels"}`` of fixed ticks, else None); ``position``
    (x0, y0, width, height as figure fractions, as drawn); ``colorbar`` (whether the axes is a
    colour bar); ``legend`` (its labels, or None); ``lines`` (:func:`_line`), ``collections``
    (:func:`_collection`), ``patches`` (:func:`_patch`), ``texts`` (:func:`_text`) and
    ``images`` (array and extent), each in drawing order. Coordinates are in data units unless
    an entry's ``coords`` says ``axes`` (axes fractions) or ``blended`` (x in axes fractions,
    y in data units, e.g. a horizontal reference line).
    """
    legend = ax.get_legend()
    return {
        "title": ax.get_title(),
        "xlabel": ax.get_xlabel(),
        "ylabel": ax.get_ylabel(),
        "xscale": ax.get_xscale(),
        "yscale": ax.get_yscale(),
        "xlim": tuple(float(v) for v in ax.get_xlim()),
        "ylim": tuple(float(v) for v in ax.get_ylim()),
        "xticks": _fixed_ticks(ax.xaxis),
        "yticks": _fixed_ticks(ax.yaxis),
        "position": tuple(float(v) for v in ax.get_position().bounds),
        "colorbar": getattr(ax, "_colorbar", None) is not None,
        "legend": [t.get_text() for t in legend.get_texts()] if legend is not None else None,
        "lines": [_line(ax, line) for line in ax.lines],
        "collections": [_collection(ax, c) for c in ax.collections],
        "patches": [_patch(ax, p) for p in ax.patches],
        "texts": [_text(ax, t) for t in ax.texts],
        "images": [_image(im) for im in ax.images],
    }


def _fixed_ticks(axis: Any) -> dict[str, Any] | None:
    """Ticks set explicitly (``set_xticks(values, labels)``): their positions and the labels
    drawn at them (the ticks inside the view), else None."""
    locator = axis.get_major_locator()
    if not isinstance(locator, FixedLocator):
        return None
    labels = [label.get_text() for label in axis.get_majorticklabels()]
    return {"values": np.array(locator.locs, dtype=float), "labels": labels}


def _coords(ax: Axes, artist: Any) -> str:
    transform = artist.get_transform()
    if transform == ax.transData:
        return "data"
    if transform == ax.transAxes:
        return "axes"
    return "blended"


def _floats(values: Any) -> np.ndarray:
    return np.array(np.ma.filled(np.ma.asarray(values, dtype=float), np.nan), dtype=float)


def _rgba(colour: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in to_rgba(colour))


def _line(ax: Axes, line: Line2D) -> dict[str, Any]:
    """A Line2D: label, x and y (float arrays, NaN where a value is missing), colour (RGBA),
    linestyle, linewidth, drawstyle, marker (as given, e.g. ``"o"`` or ``(3, 0, angle)``),
    markersize, markerfacecolor (RGBA), alpha and coords."""
    return {
        "label": line.get_label(),
        "x": _floats(line.get_xdata()),
        "y": _floats(line.get_ydata()),
        "color": _rgba(line.get_color()),
        "linestyle": line.get_linestyle(),
        "linewidth": float(line.get_linewidth()),
        "drawstyle": line.get_drawstyle(),
        "marker": line.get_marker(),
        "markersize": float(line.get_markersize()),
        "markerfacecolor": _rgba(line.get_markerfacecolor()),
        "alpha": line.get_alpha(),
        "coords": _coords(ax, line),
    }


def _collection(ax: Axes, coll: Collection) -> dict[str, Any]:
    """A collection: ``type`` (class name), label, face colours (RGBA rows), coords, and
    for a QuadMesh its ``array`` (the colour-mapped values as drawn, NaN where masked),
    ``coordinates`` (cell corners, shape (rows + 1, columns + 1, 2)), ``clim`` and ``cmap``;
    for a LineCollection its ``segments``; otherwise the vertices of its ``paths`` (e.g. the
    polygon of a ``fill_between``)."""
    out: dict[str, Any] = {
        "type": type(coll).__name__,
        "label": coll.get_label(),
        "facecolors": np.array(coll.get_facecolor(), dtype=float),
        "coords": _coords(ax, coll),
    }
    if isinstance(coll, QuadMesh):
        out["array"] = _floats(coll.get_array())
        out["coordinates"] = np.array(coll.get_coordinates(), dtype=float)
        out["clim"] = tuple(float(v) for v in coll.get_clim())
        out["cmap"] = coll.get_cmap().name
    elif isinstance(coll, LineCollection):
        out["segments"] = [np.array(seg, dtype=float) for seg in coll.get_segments()]
    else:
        out["paths"] = [np.array(path.vertices, dtype=float) for path in coll.get_paths()]
    return out


def _patch(ax: Axes, patch: Patch) -> dict[str, Any]:
    """A patch: ``type``, face colour (RGBA; its alpha is the patch's), and for a Wedge its
    ``center``, radius ``r``, ``theta1``/``theta2`` (degrees) and ``width`` (r minus the inner
    radius, None for a full sector); for any other patch the ``vertices`` of its outline."""
    out: dict[str, Any] = {
        "type": type(patch).__name__,
        "facecolor": tuple(float(v) for v in patch.get_facecolor()),
        "coords": _coords(ax, patch),
    }
    if isinstance(patch, Wedge):
        out |= {
            "center": tuple(float(v) for v in patch.center),
            "r": float(patch.r),
            "theta1": float(patch.theta1),
            "theta2": float(patch.theta2),
            "width": None if patch.width is None else float(patch.width),
        }
    else:
        outline = patch.get_patch_transform().transform(patch.get_path().vertices)
        out["vertices"] = np.array(outline, dtype=float)
    return out


def _text(ax: Axes, text: Text) -> dict[str, Any]:
    """A text: its string and position; for an annotation also ``xy`` (the annotated point,
    data units), ``xytext`` and ``textcoords`` (where the text is) and whether it has an
    arrow (an arrow from ``xytext`` to ``xy`` in data units when ``textcoords`` is ``data``)."""
    out: dict[str, Any] = {
        "text": text.get_text(),
        "position": tuple(float(v) for v in text.get_position()),
        "coords": _coords(ax, text),
    }
    if isinstance(text, Annotation):
        out |= {
            "xy": tuple(float(v) for v in text.xy),
            "xytext": tuple(float(v) for v in text.xyann),
            "textcoords": text.anncoords,
            "arrow": text.arrow_patch is not None,
        }
    return out


def _image(image: AxesImage) -> dict[str, Any]:
    return {"array": _floats(image.get_array()), "extent": tuple(image.get_extent())}

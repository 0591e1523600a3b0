r"""What every figure shares: its look, and writing PNG and GIF files atomically.

Parameters are class-K rates in 1/s (the paper normalised them by Δt; we do not). matplotlib
runs on the Agg backend; figures are rendered to memory and written atomically, and every figure
is closed, also on errors. A written figure is described for :func:`rfggd_cli.plots.drawn` when
recording is on (:mod:`rfggd_cli.plots.describe`).
"""

from __future__ import annotations

import contextlib
import io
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
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation

from rfggd_cli.artifacts import (
    check_replaceable,
    read_csv,
    record_artifact,
    write_bytes_atomic,
)
from rfggd_cli.figure_records import record as _record
from rfggd_cli.figure_records import recording
from rfggd_cli.plots.describe import describe_figure
from rfggd_cli.plots.read import csv_column, fmt

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after selecting the backend

FIGSIZE = (6.4, 4.2)  # inches, one-panel figures
DPI = 110
GIF_DPI = 72
GIF_MODE = 0o644  # like the other artifacts (mkstemp creates 0o600)
HEADROOM = 1.08  # y range above the largest time to infeasibility

RC = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "legend.framealpha": 0.85,
}
LINE_STYLES = ("-", "--", ":")
ROW_MARKERS = ("None", "o", "s", "^", "v", "D", "P", "X")  # a round of line styles each


def row_style(k: int) -> tuple[str, str]:
    """(line style, marker) of the k-th series of one colour: the three line styles, then the
    same with a marker, one marker per round, so that 24 series of a colour stay distinct."""
    return LINE_STYLES[k % len(LINE_STYLES)], ROW_MARKERS[
        (k // len(LINE_STYLES)) % len(ROW_MARKERS)
    ]


VECTOR_RC = {"svg.fonttype": "none", "svg.hashsalt": "rfggd", "pdf.fonttype": 42}
VECTOR_METADATA = {"pdf": {"CreationDate": None, "Producer": None},
                   "svg": {"Date": None}}  # fmt: skip  # the same figure: the same bytes
_FORMATS: tuple[str, ...] = ("png",)  # what png_figure writes (figure_formats)


@contextlib.contextmanager
def figure_formats(formats: Sequence[str]) -> Iterator[None]:
    """Within the block, every figure of :func:`png_figure` is also written in each vector
    format of ``formats`` ("pdf", "svg"; the PNG always), next to its PNG."""
    global _FORMATS
    before, _FORMATS = _FORMATS, ("png", *(f for f in formats if f != "png"))
    try:
        yield
    finally:
        _FORMATS = before


def save_vector(fig: Figure, out: Path, kind: str) -> None:
    """``fig`` as a PDF or SVG file at ``out``, atomically; texts stay text (SVG) or embedded
    TrueType (PDF), and no date is written, so a redraw writes the same bytes."""
    buffer = io.BytesIO()
    with plt.rc_context(VECTOR_RC):
        fig.savefig(buffer, format=kind, metadata=VECTOR_METADATA[kind])
    write_bytes_atomic(out, buffer.getvalue())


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
    """A new figure (and its axes) that is written to ``out`` on a clean exit (and in each
    vector format of :func:`figure_formats` next to it); always closed.

    What it drew is recorded for :func:`drawn` once the file is written.
    """
    with plt.rc_context(RC):
        fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained")
        try:
            yield fig, axes
            save_png(fig, out)
            description = describe_figure(fig) if recording() else None
            for kind in _FORMATS[1:]:
                save_vector(fig, out.with_suffix(f".{kind}"), kind)
            if description is not None:
                _record(out, {"kind": "png", "dpi": DPI, **description})
                for kind in _FORMATS[1:]:
                    _record(out.with_suffix(f".{kind}"), {"kind": kind, **description})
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


def symlog_scale(ax: Axes, axis: str, linthresh: float) -> None:
    """A symmetric-log ``axis`` of ``ax``: logarithmic above ``linthresh`` (> 0), linear
    through zero below it, so that zeros are drawn next to positive values spanning decades;
    labelled like :func:`log_scale`."""
    (ax.set_xscale if axis == "x" else ax.set_yscale)("symlog", linthresh=linthresh, linscale=1.0)
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_formatter(PlainLogFormatter(10.0, linthresh=linthresh))
    target.set_minor_formatter(PlainLogFormatter(10.0, labelOnlyBase=False, linthresh=linthresh))


def outside_legend(ax: Axes, **options: Any) -> None:
    """The legend of ``ax`` to the right of its frame, where it covers no data (constrained
    layout makes room for it); ``options`` as for ``Axes.legend`` (``handles``, ``ncols``)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **options)


LABEL_OFFSETS = tuple(
    (dx * r, dy * r, ha, va)
    for r in (5, 11, 18)
    for dx, dy, ha, va in (
        (0, -1, "center", "top"), (0, 1, "center", "bottom"),
        (1, 0, "left", "center"), (-1, 0, "right", "center"),
        (1, -1, "left", "top"), (-1, 1, "right", "bottom"),
        (1, 1, "left", "bottom"), (-1, -1, "right", "top"),
    )
)  # fmt: skip  # points from the labelled point, nearest first


def _drawn_points(ax: Axes) -> np.ndarray:
    """Display coordinates of every data line of ``ax``: its vertices, and 24 points along
    each segment of a line drawn with a line style, shape (n, 2)."""
    parts = [np.empty((0, 2))]
    for line in ax.lines:
        xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
        xy = xy[np.isfinite(xy).all(axis=1)]
        if not len(xy):
            continue
        at = line.get_transform().transform(xy)
        if line.get_linestyle() not in ("None", "", " ") and len(at) > 1:
            steps = np.linspace(0.0, 1.0, 24)[:, None, None]
            at = (at[:-1] + steps * (at[1:] - at[:-1])).reshape(-1, 2)
        parts.append(at)
    return np.concatenate(parts)


def place_clear(ax: Axes, labels: Sequence[Any]) -> None:
    """Move each annotation of ``labels`` (placed in offset points from its point) to the first
    offset of LABEL_OFFSETS where no line of ``ax`` runs through it, nor an earlier label (the
    first offset if none is clear). Draws the figure once to know where everything is: call it
    when the figure is complete."""
    if not labels:
        return
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    points = _drawn_points(ax)
    taken: list[Any] = []
    for label in labels:
        for dx, dy, ha, va in (*LABEL_OFFSETS, LABEL_OFFSETS[0]):
            label.xyann = (dx, dy)
            label.set_horizontalalignment(ha)
            label.set_verticalalignment(va)
            box = label.get_window_extent(renderer)
            inside = (
                (points[:, 0] > box.x0) & (points[:, 0] < box.x1)
                & (points[:, 1] > box.y0) & (points[:, 1] < box.y1)
            )  # fmt: skip
            if not inside.any() and not any(box.overlaps(other) for other in taken):
                break
        taken.append(label.get_window_extent(renderer))


def legend_below(ax: Axes, *, ncols: int = 2) -> None:
    """The legend of ``ax`` (a one-axes figure's) under the figure's axes and colour bars, in
    ``ncols`` columns: a figure legend that constrained layout makes room for, so it covers
    no data and leaves the plot its width."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.figure.legend(handles, labels, loc="outside lower center", ncols=ncols, frameon=False)


def grid_lines(ax: Axes) -> None:
    """Light grid lines for a line plot."""
    ax.grid(True, alpha=0.3, linewidth=0.6)


def cycle_colour(index: int) -> str:
    """The ``index``-th colour of the default property cycle."""
    return f"C{index % 10}"


def run_title(metrics: Mapping[str, Any], *, exclude: Sequence[str] = ()) -> str:
    """ "car, c = 0.3, x₀ = 0.5": the scenario (``info.name`` if it has one; a module scenario
    ``pkg.pendulum:SCENARIO`` by its module's name, ``pendulum``) and the constants
    its ``info.title`` names (``{info key: symbol}``), except those a sweep varies
    (``exclude``: axis names)."""
    info = metrics.get("info") or {}
    scenario = str(info.get("name") or metrics.get("scenario") or "")
    if ":" in scenario:  # a module scenario, "pkg.pendulum:SCENARIO": its module's name
        scenario = scenario.rsplit(":", 1)[0].replace("\\", "/").rsplit("/", 1)[-1]
        scenario = scenario.removesuffix(".py").rsplit(".", 1)[-1]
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
        if recording():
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
    check_replaceable(out)  # never over a file of the user's (nothing drawn yet)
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
    if recording():
        _record(out, {"kind": "gif", "dpi": GIF_DPI, "fps": fps, "frames": writer.drawn_frames})


def save_blitted_gif(
    fig: Figure,
    update: Callable[[int], object],
    frames: int,
    out: Path,
    fps: int,
    animated: Sequence[Any],
) -> None:
    """Like :func:`save_gif` for a figure whose frames differ only in the ``animated`` artists:
    everything else is rendered once at GIF_DPI, and each frame restores that background and
    draws the animated artists on it (a scene's robot and trail: ~10x faster than a full
    redraw per frame). The file is a GIF of the frames at ``fps`` as PillowWriter writes one;
    what each frame drew is recorded for :func:`drawn`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    out.parent.mkdir(parents=True, exist_ok=True)
    check_replaceable(out)
    fig.set_dpi(GIF_DPI)
    canvas = FigureCanvasAgg(fig)
    for artist in animated:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    width, height = (int(v) for v in canvas.get_width_height())
    images, described = [], []
    for frame in range(frames):
        update(frame)
        canvas.restore_region(background)
        for artist in animated:
            fig.draw_artist(artist)
        images.append(Image.frombuffer("RGBA", (width, height), bytes(canvas.buffer_rgba()),
                                       "raw", "RGBA", 0, 1))  # fmt: skip
        if recording():
            described.append(describe_figure(fig))
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(1000 / fps), loop=0)  # fmt: skip
    write_bytes_atomic(out, buffer.getvalue())
    if recording():
        _record(out, {"kind": "gif", "dpi": GIF_DPI, "fps": fps, "frames": described})


__all__ = [
    "DPI",
    "FIGSIZE",
    "GIF_DPI",
    "HEADROOM",
    "LINE_STYLES",
    "RC",
    "PlainLogFormatter",
    "cycle_colour",
    "figure_formats",
    "grid_lines",
    "labelled",
    "legend_below",
    "log_scale",
    "outside_legend",
    "params_text",
    "place_clear",
    "plain_power_label",
    "png_figure",
    "run_title",
    "save_blitted_gif",
    "save_gif",
    "save_png",
    "save_vector",
    "symlog_scale",
]

r"""What a figure drew, as plain data: the record behind :func:`rfggd_cli.plots.drawn`.

Every PNG written through :func:`rfggd_cli.plots.style.png_figure` and every GIF written through
:func:`rfggd_cli.plots.style.save_gif` is described by :func:`describe_figure` right after it is
rendered (a GIF once per frame), when recording is on
(:func:`rfggd_cli.figure_records.record_figures`), so tests compare the drawn lines, markers,
meshes, wedges, labels and units with the artifacts they came from. The record is per process
and describes the file this process last wrote to the path: it is replaced when the path is
drawn again, a failed redraw (which writes nothing) leaves it, and a file removed or changed
since is reported, never described by a stale record. At most ``MAX_DRAWN`` figures are kept
(the oldest is dropped first).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import Collection, LineCollection, QuadMesh
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Wedge
from matplotlib.text import Annotation, Text
from matplotlib.ticker import FixedLocator


def describe_figure(fig: Figure) -> dict[str, Any]:
    """The plain data of a rendered figure: size (inches), suptitle, every axes and the labels
    of each figure-level legend."""
    return {
        "size": tuple(float(v) for v in fig.get_size_inches()),
        "suptitle": fig.get_suptitle() or None,
        "axes": [describe_axes(ax) for ax in _every_axes(fig)],
        "legends": [[t.get_text() for t in legend.get_texts()] for legend in fig.legends],
    }


def _every_axes(fig: Figure) -> list[Axes]:
    """The figure's axes, each followed by its inset axes (a colour bar inset in a scene)."""
    return [a for ax in fig.axes for a in (ax, *ax.child_axes)]


def describe_axes(ax: Axes) -> dict[str, Any]:
    """One axes as plain data.

    ``title``, ``xlabel``, ``ylabel``, ``xscale``, ``yscale``, ``xlim``, ``ylim`` (as drawn);
    ``xticks``/``yticks`` (``{"values", "labels"}`` of fixed ticks, else None); ``position``
    (x0, y0, width, height as figure fractions, as drawn); ``colorbar`` (whether the axes is a
    colour bar); ``legend`` (its labels, or None); ``lines`` (:func:`_line`), ``collections``
    (:func:`_collection`), ``patches`` (:func:`_patch`), ``texts`` (:func:`_text`) and
    ``images`` (array and extent), each in drawing order; ``legend_box`` (where the legend
    is drawn: x0, y0, x1, y1 in axes fractions, or None) and ``size_points`` (the axes' width
    and height in points) for the layout checks. Coordinates are in data units unless
    an entry's ``coords`` says ``axes`` (axes fractions) or ``blended`` (x in axes fractions,
    y in data units, e.g. a horizontal reference line).
    """
    legend = ax.get_legend()
    box = ax.bbox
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
        "legend_box": None if legend is None else _box(ax, legend),
        "size_points": (box.width * 72.0 / ax.figure.dpi, box.height * 72.0 / ax.figure.dpi),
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
    markersize, markerfacecolor (RGBA), alpha, coords, and ``at``: where each point is drawn,
    in axes fractions (shape (n, 2); not finite where the axis cannot show it, e.g. zero on
    a log axis)."""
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
        "at": _at(ax, line),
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
    """A text: its string, position and ``box`` (x0, y0, x1, y1 as drawn, in axes fractions;
    None for an empty text); for an annotation also ``xy`` (the annotated point,
    data units), ``xytext`` and ``textcoords`` (where the text is) and whether it has an
    arrow (an arrow from ``xytext`` to ``xy`` in data units when ``textcoords`` is ``data``)."""
    out: dict[str, Any] = {
        "text": text.get_text(),
        "position": tuple(float(v) for v in text.get_position()),
        "coords": _coords(ax, text),
        "box": _box(ax, text) if text.get_text() else None,
    }
    if isinstance(text, Annotation):
        out |= {
            "xy": tuple(float(v) for v in text.xy),
            "xytext": tuple(float(v) for v in text.xyann),
            "textcoords": text.anncoords,
            "arrow": text.arrow_patch is not None,
        }
    return out


def _at(ax: Axes, line: Line2D) -> np.ndarray:
    """The points of ``line`` as drawn, in axes fractions (data through the axes' scales)."""
    xy = np.column_stack([_floats(line.get_xdata()), _floats(line.get_ydata())])
    if not len(xy):
        return xy.reshape(0, 2)
    with np.errstate(all="ignore"):
        shown = line.get_transform().transform(xy)
        return np.array(ax.transAxes.inverted().transform(shown), dtype=float)


def _box(ax: Axes, artist: Any) -> tuple[float, ...]:
    """The drawn extent of ``artist`` (a legend, a text) as x0, y0, x1, y1 in axes fractions."""
    extent = artist.get_window_extent().transformed(ax.transAxes.inverted())
    return tuple(float(v) for v in (extent.x0, extent.y0, extent.x1, extent.y1))


def _image(image: AxesImage) -> dict[str, Any]:
    return {"array": _floats(image.get_array()), "extent": tuple(image.get_extent())}


__all__ = ["describe_axes", "describe_figure"]

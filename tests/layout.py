"""Whether a figure can be read, checked on its drawn data (:func:`rfggd_cli.plots.drawn`).

:func:`layout_problems` lists, for a PNG drawing or one GIF frame, every

* data point the axes do not show: outside the axes, or a value the axis cannot draw (zero on
  a log axis), a marker cut by the axes' edge;
* data point a legend covers (the legend's drawn box, in axes fractions);
* label a line runs through (a text's drawn box crossed by a segment of a data line);
* pair of series in one axes drawn alike (colour, line style and marker).

Series are the lines in data units; meshes behind them (a heatmap) and filled regions are
backgrounds, which legends and labels may cover.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

EDGE = 1e-6  # axes fractions: a point on the frame is inside
SAMPLES = 24  # points per segment when a line is tested against a label


def _marked(line: Mapping[str, Any]) -> bool:
    return line["marker"] not in (None, "", " ", "None", "none")


def _margin(line: Mapping[str, Any], size: Sequence[float]) -> tuple[float, float]:
    """Half a marker of ``line`` in axes fractions (x, y); zero without markers."""
    if not _marked(line):
        return 0.0, 0.0
    half = line["markersize"] / 2.0
    return half / size[0], half / size[1]


def _shown(line: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The points of a data line with finite data (rows of ``at``), and where they are drawn."""
    data = np.column_stack([line["x"], line["y"]]).reshape(-1, 2)
    finite = np.isfinite(data).all(axis=1)
    return data[finite], np.asarray(line["at"], dtype=float).reshape(-1, 2)[finite]


def _inside(at: np.ndarray, box: Sequence[float], pad: float = 0.0) -> np.ndarray:
    x0, y0, x1, y1 = box
    return (
        (at[:, 0] > x0 + pad)
        & (at[:, 0] < x1 - pad)
        & (at[:, 1] > y0 + pad)
        & (at[:, 1] < y1 - pad)
    )


def _outside(ax: Mapping[str, Any], line: Mapping[str, Any]) -> list[str]:
    data, at = _shown(line)
    if not len(at):
        return []
    mx, my = _margin(line, ax["size_points"])
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(at).all(axis=1)
        bad |= (at[:, 0] < mx - EDGE) | (at[:, 0] > 1 + EDGE - mx)
        bad |= (at[:, 1] < my - EDGE) | (at[:, 1] > 1 + EDGE - my)
    if not bad.any():
        return []
    first = data[np.flatnonzero(bad)[0]]
    return [
        f"{ax['title']!r}: {line['label']!r} has {int(bad.sum())} point(s) not fully shown, "
        f"first at ({first[0]:.6g}, {first[1]:.6g}) (xlim {ax['xlim']}, ylim {ax['ylim']}, "
        f"{ax['xscale']}/{ax['yscale']})"
    ]


def _covered(ax: Mapping[str, Any], lines: Sequence[Mapping[str, Any]]) -> list[str]:
    box = ax["legend_box"]
    if box is None:
        return []
    out = []
    for line in lines:
        _, at = _shown(line)
        with np.errstate(invalid="ignore"):
            hidden = _inside(at[np.isfinite(at).all(axis=1)], box)
        if hidden.any():
            out.append(f"{ax['title']!r}: the legend covers {int(hidden.sum())} point(s) of "
                       f"{line['label']!r}")  # fmt: skip
    return out


def _crossed(ax: Mapping[str, Any], lines: Sequence[Mapping[str, Any]]) -> list[str]:
    out = []
    for text in ax["texts"]:
        if text.get("box") is None or not text["text"].strip():
            continue
        for line in lines:
            _, at = _shown(line)
            at = at[np.isfinite(at).all(axis=1)]
            if line["linestyle"] in ("None", "", " ", "none") or len(at) < 2:
                points = at
            else:
                steps = np.linspace(0.0, 1.0, SAMPLES)[:, None, None]
                points = (at[:-1] + steps * (at[1:] - at[:-1])).reshape(-1, 2)
            if _inside(points, text["box"]).any():
                out.append(f"{ax['title']!r}: {line['label']!r} runs through the label "
                           f"{text['text']!r}")  # fmt: skip
    return out


def _alike(ax: Mapping[str, Any], lines: Sequence[Mapping[str, Any]]) -> list[str]:
    seen: dict[tuple[Any, ...], str] = {}
    out = []
    for line in lines:
        if line["label"].startswith("_"):
            continue
        style = (tuple(line["color"]), line["linestyle"], str(line["marker"]))
        if style in seen:
            out.append(f"{ax['title']!r}: {line['label']!r} is drawn like {seen[style]!r}")
        seen.setdefault(style, line["label"])
    return out


def layout_problems(drawing: Mapping[str, Any]) -> list[str]:
    """Every readability problem of a drawing (module docstring), as one line each."""
    out = []
    for ax in drawing["axes"]:
        if ax["colorbar"]:
            continue
        lines = [line for line in ax["lines"] if line["coords"] == "data"]
        for line in lines:
            out += _outside(ax, line)
        # every labelled series, also a reference line in axes fractions (a failure's time)
        out += _covered(ax, lines) + _crossed(ax, lines) + _alike(ax, ax["lines"])
    return out

"""What a figure drew, checked against the artifacts it was drawn from.

Every ``check_*`` function reads a directory's CSV and JSON files with the standard library
(not with rfggd's readers), rebuilds what the figure must show from the figure's documented
meaning (its module docstring), and compares that with the drawn data of
:func:`rfggd_cli.plots.drawn`: lines and markers, colour-mapped meshes, polygons, FoV wedges,
texts, tick labels, axis labels and units. Values the figure plots straight from a CSV must be
equal to the bit; values it computes (a corridor, a bound u ± e, a wedge angle) are compared to
1e-12.

:func:`assert_same_drawing` compares two drawings entry by entry (a redraw with the original).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from rfggd_cli.plots import drawn

ATOL = 1e-12
GREY_CROSS = (0.55, 0.55, 0.55, 1.0)  # rejected candidates
CYCLE = [f"C{i}" for i in range(10)]


# -- reading artifacts -------------------------------------------------------------------------


def table(path: Path) -> dict[str, list[str]]:
    """A CSV file as {column: cells}, columns in file order."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    return {name: [row[i] for row in body] for i, name in enumerate(header)}


def num(tab: Mapping[str, Sequence[str]], name: str) -> np.ndarray:
    """A column as floats; empty cells are NaN."""
    return np.array([float(c) if c != "" else math.nan for c in tab[name]], dtype=float)


def flag(tab: Mapping[str, Sequence[str]], name: str) -> np.ndarray:
    return np.array([c == "true" for c in tab[name]], dtype=bool)


def metrics(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))


def rgba(colour: str) -> tuple[float, ...]:
    from matplotlib.colors import to_rgba

    return tuple(float(v) for v in to_rgba(colour))


# -- finding things in a drawing -----------------------------------------------------------------


def plot_axes(drawing: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The axes of a PNG drawing that are not colour bars."""
    return [ax for ax in drawing["axes"] if not ax["colorbar"]]


def colorbars(drawing: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [ax for ax in drawing["axes"] if ax["colorbar"]]


def titled(drawing: Mapping[str, Any], title: str) -> dict[str, Any]:
    found = [ax for ax in drawing["axes"] if ax["title"] == title]
    assert len(found) == 1, (title, [ax["title"] for ax in drawing["axes"]])
    return found[0]


def labelled(ax: Mapping[str, Any], label: str) -> dict[str, Any]:
    found = [line for line in ax["lines"] if line["label"] == label]
    assert len(found) == 1, (label, [line["label"] for line in ax["lines"]])
    return found[0]


def unlabelled(ax: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [line for line in ax["lines"] if line["label"].startswith("_")]


def of_type(ax: Mapping[str, Any], kind: str) -> list[dict[str, Any]]:
    return [c for c in ax["collections"] if c["type"] == kind]


# -- comparing -----------------------------------------------------------------------------------


def assert_xy(line: Mapping[str, Any], x: Any, y: Any, *, exact: bool = True) -> None:
    """The line's data is (x, y): equal to the bit (NaN equals NaN), or to ATOL."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    assert line["x"].shape == x.shape and line["y"].shape == y.shape, (line["label"], x.shape)
    if exact:
        np.testing.assert_array_equal(line["x"], x, err_msg=line["label"])
        np.testing.assert_array_equal(line["y"], y, err_msg=line["label"])
    else:
        np.testing.assert_allclose(line["x"], x, rtol=0, atol=ATOL, err_msg=line["label"])
        np.testing.assert_allclose(line["y"], y, rtol=0, atol=ATOL, err_msg=line["label"])


def assert_same_drawing(a: Any, b: Any, where: str = "drawing") -> None:
    """Two drawings are equal entry by entry (arrays to the bit, NaN equal to NaN)."""
    if isinstance(a, Mapping):
        assert isinstance(b, Mapping) and set(a) == set(b), (where, set(a) ^ set(b))
        for key in a:
            assert_same_drawing(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=where)
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), (where, a, b)
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_drawing(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, (where, a, b)


def assert_image_size(path: Path, drawing: Mapping[str, Any]) -> None:
    """The file's pixel size is the drawn figure size at the drawn dpi."""
    size = drawing["size"] if drawing["kind"] == "png" else drawing["frames"][0]["size"]
    with Image.open(path) as image:
        expected = tuple(round(v * drawing["dpi"]) for v in size)
        assert abs(image.size[0] - expected[0]) <= 1 and abs(image.size[1] - expected[1]) <= 1
        frames = getattr(image, "n_frames", 1)
    if drawing["kind"] == "gif":
        assert frames == len(drawing["frames"])


# -- Fig. 3: heatmap.png ---------------------------------------------------------------------------


def _grid(
    tab: Mapping[str, Sequence[str]], names: Sequence[str], column: str = "time_to_infeasibility"
) -> tuple[list, dict]:
    """Sorted distinct values per axis and {axis values: the column (time to infeasibility)}."""
    values = [sorted(set(num(tab, n).tolist())) for n in names]
    cells = {}
    tti = num(tab, column)
    columns = [num(tab, n) for n in names]
    for i, t in enumerate(tti):
        cells[tuple(float(c[i]) for c in columns)] = float(t)
    return values, cells


def check_edges(edges: np.ndarray, values: Sequence[float], log: bool) -> None:
    """Cell edges halfway between consecutive grid values (geometrically on a log axis), the
    outer edges mirrored about the outer values (a single value: ±0.5, or ×/÷2 on a log
    axis); every value inside its own cell."""
    v = np.asarray(values, dtype=float)
    assert edges.shape == (v.size + 1,)
    if v.size == 1:
        expected = np.array([v[0] / 2, v[0] * 2]) if log else np.array([v[0] - 0.5, v[0] + 0.5])
    else:
        x = np.log(v) if log else v
        mid = (x[1:] + x[:-1]) / 2
        expected = np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])
        expected = np.exp(expected) if log else expected
    np.testing.assert_allclose(edges, expected, rtol=1e-12, atol=ATOL)
    assert ((edges[:-1] < v) & (v < edges[1:])).all()


def check_mesh(
    ax: Mapping[str, Any],
    heatmap_csv: Path,
    names: Sequence[str],
    *,
    vmax: float | None,
    fixed: Mapping[str, float] | None = None,
    column: str = "time_to_infeasibility",
    clim: tuple[float, float] | None = None,
    cmap: str = "viridis",
) -> None:
    """The axes' QuadMesh is the (names[0], names[1]) plane of heatmap.csv: one cell per grid
    point, NaN where a point has no row, axis 0 along x, cell edges halfway between grid
    values (geometrically on a log axis), colours from 0 to ``vmax`` (default: the largest
    value). ``fixed``: the values of the other axes (the plane's)."""
    tab = table(heatmap_csv)
    axis_names = list(tab)[: list(tab).index("time_to_infeasibility")]
    values, cells = _grid(tab, axis_names, column)
    fixed = dict(fixed or {})
    (mesh,) = of_type(ax, "QuadMesh")
    xs, ys = values[axis_names.index(names[0])], values[axis_names.index(names[1])]
    expected = np.full((len(ys), len(xs)), np.nan)
    for key, tti in cells.items():
        point = dict(zip(axis_names, key, strict=True))
        if all(point[n] == v for n, v in fixed.items()):
            expected[ys.index(point[names[1]]), xs.index(point[names[0]])] = tti
    np.testing.assert_array_equal(mesh["array"].reshape(expected.shape), expected)
    corners = mesh["coordinates"]
    assert corners.shape == (len(ys) + 1, len(xs) + 1, 2)
    check_edges(corners[0, :, 0], xs, ax["xscale"] in ("log", "symlog"))
    check_edges(corners[:, 0, 1], ys, ax["yscale"] in ("log", "symlog"))
    rows, columns = corners.shape[:2]
    np.testing.assert_array_equal(corners[..., 0], np.tile(corners[0, :, 0], (rows, 1)))
    np.testing.assert_array_equal(corners[..., 1].T, np.tile(corners[:, 0, 1], (columns, 1)))
    top = vmax if vmax is not None else np.nanmax(expected)
    assert mesh["clim"] == (clim or (0.0, max(float(top), 1.0)))
    assert mesh["cmap"] == cmap


def geometric(values: Sequence[float]) -> bool:
    """≥ 3 positive values with a constant ratio and no constant difference (a log axis)."""
    v = np.asarray(values, dtype=float)
    if v.size < 3 or not (v > 0).all():
        return False
    r = np.diff(np.log(v))
    return bool(np.allclose(r, r[0], rtol=1e-6) and not np.allclose(np.diff(v), np.diff(v)[0]))


PANELS = {  # per-cell metric: (panel title, colour bar label, colour map)
    "time_to_infeasibility": ("time to infeasibility", "steps until infeasible", "viridis"),
    "reward_sum": ("reward sum", "reward sum Σ r_t", "magma"),
    "time_to_unsafety": ("time to unsafety", "steps until unsafe (h < 0)", "cividis"),
}


def heatmap_panels(run_dir: Path) -> list[str]:
    """The metrics heatmap.png must show: sweep.metrics of config.yaml where heatmap.csv has
    them, else those of PANELS in the file that vary over its cells, else the time to
    infeasibility."""
    import yaml

    tab = table(run_dir / "heatmap.csv")
    configured = (yaml.safe_load((run_dir / "config.yaml").read_text())["sweep"] or {}).get(
        "metrics"
    )
    present = [name for name in PANELS if name in tab]
    if configured:
        return [name for name in configured if name in present]
    varying = [n for n in present if len(set(num(tab, n)[np.isfinite(num(tab, n))])) > 1]
    return varying or ["time_to_infeasibility"]


def check_heatmap(run_dir: Path, labels: Sequence[str]) -> dict[str, Any]:
    """heatmap.png of a sweep: one panel per metric (:func:`heatmap_panels`), each the mesh (two
    or more axes: the plane of the first two at the first value of the others) or the line (one
    axis) of that column of heatmap.csv; ``labels`` are the expected axis labels with units;
    colours (steps from 0 to the horizon, a reward over its range) and the horizon line at
    max_steps."""
    d = drawn(run_dir / "heatmap.png")
    m = metrics(run_dir)
    tab = table(run_dir / "heatmap.csv")
    names = list(tab)[: list(tab).index("time_to_infeasibility")]
    assert names == m["axes"]
    shown = heatmap_panels(run_dir)
    axes, bars = plot_axes(d), colorbars(d)
    assert len(axes) == len(shown)
    if len(shown) == 1:
        assert axes[0]["title"].startswith(PANELS[shown[0]][0]) and not d["suptitle"]
    else:
        assert d["suptitle"].startswith("sweep")
    heading = d["suptitle"] or axes[0]["title"]
    times = set(tab["time_to_infeasibility"])
    if "time_to_infeasibility" not in shown and len(times) == 1:  # left out as flat: said so
        assert f"(T = {next(iter(times))} steps in every cell)" in heading
    else:
        assert "steps in every cell" not in heading
    for k, (ax, metric) in enumerate(zip(axes, shown, strict=True)):
        title, bar_label, cmap = PANELS[metric]
        if len(shown) > 1:
            assert ax["title"].startswith(title)
        values, cells = _grid(tab, names, metric)
        steps = metric != "reward_sum"
        if len(names) == 1:
            line = labelled(ax, title)
            assert_xy(line, values[0], [cells[(v,)] for v in values[0]])
            assert line["marker"] == "o"
            if steps:
                assert_xy(labelled(ax, "horizon"), [0, 1], [m["max_steps"]] * 2)
                assert labelled(ax, "horizon")["coords"] == "blended"
                top = max(max(cells.values()), m["max_steps"], 1.0)
                assert ax["ylim"] == (-0.04 * top, 1.08 * top)  # T = 0 drawn inside the frame
            assert (ax["xlabel"], ax["ylabel"]) == (labels[0], bar_label)
            assert ax["xscale"] == ("log" if geometric(values[0]) else "linear")
            continue
        fixed = {n: values[i][0] for i, n in enumerate(names) if i >= 2}
        plane = [v for key, v in cells.items()
                 if all(key[i] == fixed[n] for i, n in enumerate(names) if i >= 2)]  # fmt: skip
        plane = np.array(plane)[np.isfinite(plane)]
        if metric == "reward_sum":
            low, high = float(plane.min()), float(plane.max())
            clim = (low, high if high > low else low + 1.0)
        else:
            top = m["max_steps"] + (metric == "time_to_unsafety")
            clim = (0.0, float(top))
        check_mesh(ax, run_dir / "heatmap.csv", names[:2], vmax=None, fixed=fixed,
                   column=metric, clim=clim, cmap=cmap)  # fmt: skip
        assert (ax["xlabel"], ax["ylabel"]) == tuple(labels[:2])
        assert ax["xscale"] == ("log" if geometric(values[0]) else "linear")
        assert ax["yscale"] == ("log" if geometric(values[1]) else "linear")
        for name, value in fixed.items():
            assert f"{name} = {value:.4g}" in ax["title"]
        assert bars[k]["ylabel"] == bar_label
    if len(names) > 1:
        assert len(bars) == len(shown)
    return d


# -- Fig. 4: iterates.png, tti_vs_iteration.png ------------------------------------------------


def path_rows(tab: Mapping[str, Sequence[str]], start: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the accepted iterates of global start ``start`` by iteration (file order within
    an iteration), and every other row."""
    accepted = flag(tab, "accepted") & (num(tab, "start") == start)
    rows = [i for i in np.argsort(num(tab, "iteration"), kind="stable") if accepted[i]]
    return np.array(rows, dtype=int), np.flatnonzero(~accepted)


def check_iterates(run_dir: Path) -> dict[str, Any]:
    """iterates.png: the chosen start's accepted (θ₁, θ₂) in iteration order, joined by one arrow
    per step that moves, start and end marked; every other candidate a grey cross; the map of
    heatmap.csv behind them; parameter axes in 1/s, log-scaled where the iterates run far
    beyond the map."""
    d = drawn(run_dir / "iterates.png")
    m = metrics(run_dir)
    names = m["param_names"][:2]
    tab = table(run_dir / "iterations.csv")
    path, others = path_rows(tab, m["start"])
    xy = np.column_stack([num(tab, n) for n in names])
    (ax,) = plot_axes(d)
    assert (ax["xlabel"], ax["ylabel"]) == (f"{names[0]} (1/s)", f"{names[1]} (1/s)")
    assert ax["title"].startswith("RFGGD iterates")
    several = len(set(tab["start"])) > 1
    crosses = labelled(ax, "other candidate (rejected, other starts)" if several else
                       "rejected candidate")  # fmt: skip
    assert_xy(crosses, xy[others, 0], xy[others, 1])
    assert (crosses["marker"], crosses["color"]) == ("x", GREY_CROSS)
    points = xy[path][np.isfinite(xy[path]).all(axis=1)]
    line = labelled(ax, "accepted iterate")
    assert_xy(line, points[:, 0], points[:, 1])
    start = labelled(ax, "start θ₀" if m["start"] == 0 else f"start (global start {m['start']})")
    assert_xy(start, points[:1, 0], points[:1, 1])
    assert_xy(labelled(ax, "end"), points[-1:, 0], points[-1:, 1])
    np.testing.assert_array_equal(points[-1], [m["params_final"][n] for n in names])
    if m["start"] == 0:
        np.testing.assert_array_equal(points[0], [m["params_initial"][n] for n in names])
    moves = [(a, b) for a, b in itertools.pairwise(points) if not np.allclose(a, b)]
    arrows = [t for t in ax["texts"] if t.get("arrow")]
    assert [(t["xytext"], t["xy"]) for t in arrows] == [(tuple(a), tuple(b)) for a, b in moves]
    assert all(t["textcoords"] == "data" and t["text"] == "" for t in arrows)
    heatmap = run_dir / "heatmap.csv"
    meshes = of_type(ax, "QuadMesh")
    if heatmap.is_file():
        check_mesh(ax, heatmap, names, vmax=None)
        (bar,) = colorbars(d)
        assert bar["ylabel"] == "steps until infeasible"
        corners = meshes[0]["coordinates"]
        grid, _ = _grid(table(heatmap), names)
        for column, scale in ((0, ax["xscale"]), (1, ax["yscale"])):
            both = np.concatenate([xy[:, column][np.isfinite(xy[:, column])],
                                   corners[..., column].ravel()])  # fmt: skip
            far = (both >= 0).all() and np.ptp(both) > 3.0 * np.ptp(corners[..., column])
            log = far or geometric(grid[column])
            # an iterate at 0 (a rate shrunk to its bound) on a symmetric-log axis, drawn
            assert scale == ("linear" if not log else "symlog" if (both == 0).any() else "log")
    else:
        assert not meshes
    return d


def physical_limit(m: Mapping[str, Any]) -> int:
    limit = int(m["max_steps"])
    info = m.get("info") or {}
    if info.get("max_feasible_steps") is not None:
        limit = min(limit, int(info["max_feasible_steps"]))
    return limit


def check_tti(run_dir: Path) -> dict[str, Any]:
    """tti_vs_iteration.png: T of the chosen start's accepted iterates against the iteration (a
    post step plot), every other candidate a grey cross, the physical limit dashed; the step
    function at each iteration k ≥ 1 is metrics ``time_to_infeasibility_per_iteration[k]``."""
    d = drawn(run_dir / "tti_vs_iteration.png")
    m = metrics(run_dir)
    tab = table(run_dir / "iterations.csv")
    path, others = path_rows(tab, m["start"])
    it, tti = num(tab, "iteration"), num(tab, "time_to_infeasibility")
    (ax,) = plot_axes(d)
    assert ax["xlabel"] == "RFGGD iteration"
    assert ax["ylabel"] == "time to infeasibility (steps)"
    assert ax["title"].startswith("time to infeasibility per iteration")
    line = labelled(ax, "accepted iterate")
    keep = path[np.isfinite(it[path]) & np.isfinite(tti[path])]
    assert_xy(line, it[keep], tti[keep])
    assert (line["drawstyle"], line["marker"]) == ("steps-post", "o")
    several = len(set(tab["start"])) > 1
    crosses = labelled(ax, "other candidate (rejected, other starts)" if several else
                       "rejected candidate")  # fmt: skip
    assert_xy(crosses, it[others], tti[others])
    limit = physical_limit(m)
    assert_xy(labelled(ax, "physical limit"), [0, 1], [limit, limit])
    top = max(tti[keep].max(), limit, 1.0)
    assert ax["ylim"] == (-0.04 * top, 1.08 * top)  # T = 0 is drawn above the frame's edge
    per = m["time_to_infeasibility_per_iteration"]
    assert len(per) == m["iterations"] + 1
    for k in range(1 if m["start"] else 0, len(per)):
        at = line["y"][line["x"] <= k]
        assert at.size and at[-1] == per[k], (k, per)
    return d


# -- Fig. 2: the car's trajectory.png --------------------------------------------------------------


def car_run(path: Path) -> dict[str, Any]:
    """A car trajectory cut after its first infeasible row."""
    tab = table(path)
    feasible = flag(tab, "feasible")
    bad = np.flatnonzero(~feasible)
    end = int(bad[0]) + 1 if bad.size else feasible.size
    return {
        "t": num(tab, "t")[:end],
        "x": num(tab, "x")[:end],
        "step": num(tab, "step")[:end],
        "infeasible": int(bad[0]) if bad.size else None,
        "params": (num(tab, "a")[0], num(tab, "b")[0]),
    }


def check_car_trajectory(run_dir: Path) -> dict[str, Any]:
    """The car's trajectory.png: x(t) of the initial and the adapted θ (or of θ), each up to its
    first infeasible step, that step marked × and named in the run's legend entry; the rear
    vehicle at t, the front one at 1 + c t and the safe gap between them shaded."""
    d = drawn(run_dir / "trajectory.png")
    m = metrics(run_dir)
    c = m["info"]["c"]
    (ax,) = plot_axes(d)
    assert (ax["xlabel"], ax["ylabel"]) == ("time t (s)", "position x (m)")
    assert ax["title"] == f"car, c = {c:.4g}, x₀ = {m['info']['x0']:.4g}"
    initial = run_dir / "trajectory_initial.csv"
    runs = [("adapted θ" if initial.is_file() else "θ", run_dir / "trajectory.csv")]
    if initial.is_file():
        runs.insert(0, ("initial θ", initial))
    runs = [(label, car_run(path)) for label, path in runs]
    t_end = max(float(np.nanmax(run["t"])) for _, run in runs)
    if 1 / (1 - c) <= 1.5 * t_end:
        t_end = max(t_end, 1 / (1 - c))
    t = np.linspace(0.0, t_end, 240)
    assert_xy(labelled(ax, "rear vehicle (t)"), t, t, exact=False)
    assert_xy(labelled(ax, f"front vehicle (1 + {c:g} t)"), t, 1 + c * t, exact=False)
    (gap,) = of_type(ax, "FillBetweenPolyCollection")
    assert gap["label"] == "safe gap"
    vertices = np.concatenate(gap["paths"])
    assert (vertices[:, 1] >= vertices[:, 0] - 1e-9).all()  # above the rear vehicle
    assert (vertices[:, 1] <= 1 + c * vertices[:, 0] + 1e-9).all()  # below the front one
    crosses = [line for line in unlabelled(ax) if line["marker"] == "x"]
    assert not [text for text in ax["texts"] if text["text"].strip()]  # no label on the plot
    failing = 0
    for index, (label, run) in enumerate(runs):
        a, b = run["params"]
        text = f"{label}: a = {a:.3g}, b = {b:.3g} (1/s)"
        k = run["infeasible"]
        text += (", feasible throughout" if k is None else
                 f", infeasible at step {int(run['step'][k])}")  # fmt: skip
        line = labelled(ax, text)
        assert_xy(line, run["t"], run["x"])
        assert line["color"] == rgba(CYCLE[index])
        if k is None:
            continue
        last = np.flatnonzero(np.isfinite(run["t"]) & np.isfinite(run["x"]))[-1]
        cross = crosses[failing]
        failing += 1
        assert_xy(cross, run["t"][last : last + 1], run["x"][last : last + 1])
        assert cross["color"] == rgba(CYCLE[index])
    assert failing == len(crosses)
    final = next(run for label, run in runs if label != "initial θ")
    tti = m.get("final_time_to_infeasibility", m["time_to_infeasibility"])
    assert (final["infeasible"] if final["infeasible"] is not None else m["max_steps"]) == tti
    return d


# -- Fig. 5: the leader-follower panels and animation --------------------------------------------


def lf_run(path: Path) -> dict[str, np.ndarray]:
    tab = table(path)
    names = ("t", "x", "y", "psi", "leader_x", "leader_y", "v", "omega", "reward",
             "h1", "h2", "h3")  # fmt: skip
    run = {name: num(tab, name) for name in names}
    state = np.column_stack([run[n] for n in ("t", "x", "y", "psi", "leader_x", "leader_y")])
    run["valid"] = np.flatnonzero(np.isfinite(state).all(axis=1))
    return run


def geometry(m: Mapping[str, Any]) -> tuple[float, float, float]:
    info = m["info"]
    return float(info["fov_deg"]), float(info["s_min"]), float(info["s_max"])


def check_wedge(patch: Mapping[str, Any], x: float, y: float, psi: float, geo: tuple) -> None:
    """A FoV wedge: centre (x, y), radius s_max, inner radius s_min, ±FoV/2 around ψ."""
    fov, s_min, s_max = geo
    assert patch["type"] == "Wedge"
    assert patch["center"] == (x, y)
    assert (patch["r"], patch["width"]) == (s_max, s_max - s_min)
    np.testing.assert_allclose(
        [patch["theta1"], patch["theta2"]],
        [math.degrees(psi) - fov / 2, math.degrees(psi) + fov / 2],
        rtol=0,
        atol=ATOL,
    )


def check_lf_panels(
    png: Path, runs: Sequence[tuple[str, Path]], m: Mapping[str, Any]
) -> dict[str, Any]:
    """leader_follower.png / compare_panels.png (paper Fig. 5): (a) the leader's path, each
    follower's path and five FoV wedges (with heading markers, leader dots and time labels)
    along the first and the last run; (b) the reward, (c) v and ω, (d) h₁, h₂, h₃ against
    time, one colour per run."""
    d = drawn(png)
    geo = geometry(m)
    data = [(label, lf_run(path)) for label, path in runs]
    scene = titled(d, "(a) scene and field of view")
    assert (scene["xlabel"], scene["ylabel"]) == ("x (m)", "y (m)")
    first = data[0][1]
    leader = labelled(scene, "leader")
    assert_xy(leader, first["leader_x"], first["leader_y"])
    assert (leader["linestyle"], leader["color"]) == ("--", rgba("k"))
    for index, (label, run) in enumerate(data):
        line = labelled(scene, f"follower, {label}")
        assert_xy(line, run["x"], run["y"])
        assert line["color"] == rgba(CYCLE[index])
    markers = unlabelled(scene)
    patches = list(scene["patches"])
    times = [t for t in scene["texts"] if t["text"].endswith(" s")]
    for index in sorted({0, len(data) - 1}):
        run = data[index][1]
        valid = run["valid"]
        rows = valid[np.linspace(0, valid.size - 1, 5).round().astype(int)]
        for row in rows:
            x, y, psi = run["x"][row], run["y"][row], run["psi"][row]
            check_wedge(patches.pop(0), x, y, psi, geo)
            heading, dot = markers.pop(0), markers.pop(0)
            assert_xy(heading, [x], [y])
            assert heading["marker"] == (3, 0, math.degrees(psi) - 90.0)
            assert heading["color"] == rgba(CYCLE[index])
            assert_xy(dot, [run["leader_x"][row]], [run["leader_y"][row]])
            assert (dot["marker"], dot["color"]) == ("o", rgba("k"))
            if index == 0:
                note = times.pop(0)
                assert note["text"] == f"{run['t'][row]:.1f} s"
                assert note["xy"] == (run["leader_x"][row], run["leader_y"][row])
    assert not patches and not markers and not times
    panels = (
        ("(b) reward", ("reward",), "reward r_t (smooth min of h)"),
        ("(c) inputs", ("v", "omega"), "v (m/s), ω (rad/s)"),
        ("(d) barriers", ("h1", "h2", "h3"), "barrier value (normalised)"),
    )
    for title, columns, ylabel in panels:
        ax = titled(d, title)
        assert (ax["xlabel"], ax["ylabel"]) == ("time t (s)", ylabel)
        lines = list(ax["lines"])
        assert len(lines) == len(data) * len(columns)
        for index, (_, run) in enumerate(data):
            for column, style in zip(columns, ("-", "--", ":"), strict=False):
                line = lines.pop(0)
                assert_xy(line, run["t"], run[column])
                assert (line["linestyle"], line["color"]) == (style, rgba(CYCLE[index]))
    runs = [label for label, _ in data]
    assert titled(d, "(b) reward")["legend"] == runs
    several = runs if len(runs) > 1 else []  # which colour is which run, where there are more
    assert titled(d, "(c) inputs")["legend"] == [*several, "v (m/s)", "ω (rad/s)"]
    assert titled(d, "(d) barriers")["legend"] == [
        *several, "h₁ (s ≤ s_max)", "h₂ (s ≥ s_min)", "h₃ (field of view)"
    ]  # fmt: skip
    return d


def frame_rows(runs: Sequence[dict[str, np.ndarray]], frames: int = 60) -> list[float]:
    """The animation's frame times: ``frames`` instants over the longest run (fewer if the runs
    have fewer rows)."""
    start = min(run["t"][run["valid"][0]] for run in runs)
    end = max(run["t"][run["valid"][-1]] for run in runs)
    rows = max(run["valid"].size for run in runs)
    return list(np.linspace(start, end, max(1, min(frames, rows))))


def check_follow_gif(
    gif: Path,
    runs: Sequence[tuple[str, Path]],
    m: Mapping[str, Any],
    *,
    frames: int = 60,
    pixels: int = 3,
) -> dict[str, Any]:
    """follow.gif / compare_follow.gif: per frame and per run (one subplot each, titled by its
    label) the follower at its last state at or before the frame time (a triangle along ψ), the
    leader dot, the FoV wedge, the trail of the last second and a window of ±s_max around the
    midpoint, with the time in the caption. In ``pixels`` frames spread over the animation the
    GIF's own pixels are read back: the follower's colour where the follower is drawn, black
    where the leader is. ``frames``: the frame count asked of the animation (60 when ``rfggd``
    draws it)."""
    d = drawn(gif)
    geo = geometry(m)
    s_max = geo[2]
    data = [(label, lf_run(path)) for label, path in runs]
    times = frame_rows([run for _, run in data], frames)
    assert d["kind"] == "gif" and len(d["frames"]) == len(times)
    for frame, t in zip(d["frames"], times, strict=True):
        assert frame["suptitle"] == f"t = {t:.2f} s"
        assert len(frame["axes"]) == len(data)
        for index, (ax, (label, run)) in enumerate(zip(frame["axes"], data, strict=True)):
            assert ax["title"] == label
            valid = run["valid"]
            position = int(np.searchsorted(run["t"][valid], t, side="right")) - 1
            row = int(valid[min(max(position, 0), valid.size - 1)])
            x, y, psi = run["x"][row], run["y"][row], run["psi"][row]
            lx, ly = run["leader_x"][row], run["leader_y"][row]
            path, trail, follower, leader, bar = ax["lines"]
            assert_xy(path, run["leader_x"], run["leader_y"])
            since = (run["t"] >= run["t"][row] - 1.0) & (np.arange(run["t"].size) <= row)
            assert_xy(trail, run["x"][since], run["y"][since])
            assert_xy(follower, [x], [y])
            assert follower["marker"] == (3, 0, math.degrees(psi) - 90.0)
            assert follower["color"] == trail["color"] == rgba(CYCLE[index])
            assert_xy(leader, [lx], [ly])
            assert leader["color"] == rgba("k")
            assert bar["coords"] == "axes"
            (wedge,) = ax["patches"]
            check_wedge(wedge, x, y, psi, geo)
            cx, cy = (x + lx) / 2, (y + ly) / 2
            np.testing.assert_allclose(ax["xlim"], (cx - s_max, cx + s_max), rtol=0, atol=ATOL)
            np.testing.assert_allclose(ax["ylim"], (cy - s_max, cy + s_max), rtol=0, atol=ATOL)
    picks = sorted({round(k) for k in np.linspace(0, len(times) - 1, pixels)}) if pixels else []
    with Image.open(gif) as image:
        for index in picks:
            image.seek(index)
            check_frame_pixels(image.convert("RGB"), d["frames"][index], d["dpi"])
    return d


def _pixel(frame: Mapping[str, Any], ax: Mapping[str, Any], dpi: float, x: float, y: float):
    """Image (column, row) of data point (x, y) in ``ax`` of a drawn frame."""
    width, height = (v * dpi for v in frame["size"])
    x0, y0, w, h = ax["position"]
    fx = (x - ax["xlim"][0]) / (ax["xlim"][1] - ax["xlim"][0])
    fy = (y - ax["ylim"][0]) / (ax["ylim"][1] - ax["ylim"][0])
    return (x0 + fx * w) * width, (1.0 - (y0 + fy * h)) * height


def _near(image: Image.Image, col: float, row: float, colour: tuple, tol: int) -> bool:
    """Whether a pixel within 1 px of (col, row) has ``colour`` (RGB 0–255) to ``tol``."""
    for dc in (-1, 0, 1):
        for dr in (-1, 0, 1):
            c, r = int(col + dc), int(row + dr)
            if 0 <= c < image.width and 0 <= r < image.height:
                pixel = image.getpixel((c, r))
                if all(abs(p - q) <= tol for p, q in zip(pixel, colour, strict=True)):
                    return True
    return False


def check_frame_pixels(image: Image.Image, frame: Mapping[str, Any], dpi: float) -> None:
    """The follower is drawn in its run's colour and the leader in black where the frame's
    data puts them (GIF colours are palette-quantised: 40 levels of tolerance)."""
    for index, ax in enumerate(frame["axes"]):
        _, _, follower, leader, _ = ax["lines"]
        colour = tuple(round(255 * v) for v in rgba(CYCLE[index])[:3])
        col, row = _pixel(frame, ax, dpi, follower["x"][0], follower["y"][0])
        assert _near(image, col, row, colour, 40), (index, col, row, colour)
        col, row = _pixel(frame, ax, dpi, leader["x"][0], leader["y"][0])
        assert _near(image, col, row, (0, 0, 0), 60), (index, col, row)


# -- generic figures: trajectory.png, barriers.png ---------------------------------------------


def failing_time(tab: Mapping[str, Sequence[str]]) -> float | None:
    bad = np.flatnonzero(~flag(tab, "feasible"))
    return float(num(tab, "t")[bad[0]]) if bad.size else None


def check_failure_line(ax: Mapping[str, Any], t_fail: float | None, colour: str) -> None:
    lines = [line for line in ax["lines"] if line["label"] == "first infeasible"]
    if t_fail is None:
        assert not lines
        return
    (line,) = lines
    assert_xy(line, [t_fail, t_fail], [0, 1])
    assert (line["linestyle"], line["color"], line["coords"]) == ("-.", rgba(colour), "blended")


def _unit_panels(names: Sequence[str], units: Mapping[str, str]) -> list[tuple[list, str]]:
    """Names grouped by declared unit, in the order of each group's first name."""
    out: dict[str, list[str]] = {}
    for name in names:
        out.setdefault(units.get(name, ""), []).append(name)
    return [(group, unit) for unit, group in out.items()]


def check_generic_trajectory(run_dir: Path) -> dict[str, Any]:
    """The generic trajectory.png: the states, the signals and the inputs against time, one
    panel per declared unit (``info.units``; those without one share a panel), each axis
    labelled with its names and unit; each bounded input with its bounds u + e (max row) and
    u − e (min row) dashed and its active steps (e ≤ 1e-9) marked, the first infeasible step
    dotted."""
    d = drawn(run_dir / "trajectory.png")
    m = metrics(run_dir)
    units = m["info"].get("units", {})
    tab = table(run_dir / "trajectory.csv")
    t = num(tab, "t")
    signals = m.get("signals", [])
    states = [s for s in m["states"] if s not in signals]
    panels = [("state", g, u) for g, u in _unit_panels(states, units)]
    panels += [("signal", g, u) for g, u in _unit_panels(signals, units)]
    panels += [("input", g, u) for g, u in _unit_panels(m["inputs"], units)]
    axes = plot_axes(d)
    assert len(axes) == max(2, len(panels))
    assert axes[0]["title"] == (m["info"].get("name") or m["scenario"])
    assert axes[-1]["xlabel"] == "time t (s)"
    for ax, (kind, group, unit) in zip(axes, panels, strict=False):
        label = f"{', '.join(group)} ({unit})" if unit else kind
        if kind == "input":
            label = f"{label}, bounds dashed" if unit else "input (bounds dashed)"
        assert ax["ylabel"] == label
        assert unit or not any(units.get(name) for name in group)  # one unit per axis
        rest = [line for line in ax["lines"] if line["label"] != "first infeasible"]
        for name in group:
            line = rest.pop(0)
            index = {"state": states, "signal": signals, "input": m["inputs"]}[kind].index(name)
            assert line["label"] == name
            assert_xy(line, t, num(tab, name))
            assert line["color"] == rgba(CYCLE[index])
            if kind != "input":
                continue
            u = num(tab, name)
            for side, sign in (("max", 1.0), ("min", -1.0)):
                if f"margin_{name}_{side}" not in tab:
                    continue
                margin = num(tab, f"margin_{name}_{side}")
                bound = rest.pop(0)
                assert_xy(bound, t, u + sign * margin, exact=False)
                assert (bound["linestyle"], bound["color"]) == ("--", rgba(CYCLE[index]))
                active = np.isfinite(margin) & (margin <= 1e-9)
                if active.any():
                    ticks = rest.pop(0)
                    assert ticks["marker"] == "|"
                    assert_xy(ticks, t[active], u[active])
        assert not rest
    for ax in axes:
        check_failure_line(ax, failing_time(tab), "0.3")
    return d


def check_generic_barriers(run_dir: Path, runs: Sequence[tuple[str, Path]]) -> dict[str, Any]:
    """barriers.png: the certificates (top) and every QP row's margin (bottom) against time, per
    labelled run (one colour each and one line style per certificate or row when there are
    several runs), zero lines, the first infeasible step of each run dotted."""
    d = drawn(run_dir / "barriers.png")
    m = metrics(run_dir)
    top, bottom = plot_axes(d)
    assert top["ylabel"] == "barrier / Lyapunov value"
    assert bottom["ylabel"] == "QP row margin e = h − Gz"
    assert bottom["xlabel"] == "time t (s)"
    several = len(runs) > 1
    tops = [ln for ln in top["lines"] if ln["label"] != "first infeasible"]
    bottoms = [ln for ln in bottom["lines"] if ln["label"] != "first infeasible"]
    for index, (label, path) in enumerate(runs):
        tab = table(path)
        t = num(tab, "t")
        margins = [c for c in tab if c.startswith("margin_")]
        assert margins, path
        for k, name in enumerate(m["certificates"]):
            line = tops.pop(0)
            assert line["label"] == (f"{label}: {name}" if several else name)
            assert_xy(line, t, num(tab, name))
            assert line["color"] == rgba(CYCLE[index] if several else CYCLE[k])
            assert line["linestyle"] == (("-", "--", ":")[k % 3] if several else "-")
        for k, name in enumerate(margins):
            line = bottoms.pop(0)
            shown = name.removeprefix("margin_")
            assert line["label"] == (f"{label}: {shown}" if several else shown)
            assert_xy(line, t, num(tab, name))
            assert line["color"] == rgba(CYCLE[index] if several else CYCLE[k])
    zero_top, zero_bottom = tops.pop(), bottoms.pop()
    assert not tops and not bottoms
    for zero in (zero_top, zero_bottom):
        assert_xy(zero, [0, 1], [0, 0])
    fails = [failing_time(table(path)) for _, path in runs]
    for ax in (top, bottom):
        marks = [ln for ln in ax["lines"] if ln["label"] == "first infeasible"]
        assert [ln["x"][0] for ln in marks] == [t for t in fails if t is not None]
    return d


# -- bounds.png -----------------------------------------------------------------------------------


def check_bounds(run_dir: Path) -> dict[str, Any]:
    """bounds.png: one panel per bounded input (u, its max bound u + e and min bound u − e from
    the margins, the active steps marked on the bound), then the limiting rows: every failing
    candidate of iterations.csv at (T Δt, each limiting row), or for an online run every
    infeasible look-ahead at (t, its limiting rows), and the run's own failing step as a black
    cross; one tick per QP row. Input axes carry their declared unit (``info.units``)."""
    d = drawn(run_dir / "bounds.png")
    m = metrics(run_dir)
    tab = table(run_dir / "trajectory.csv")
    t = num(tab, "t")
    rows = [c.removeprefix("margin_") for c in tab if c.startswith("margin_")]
    inputs = []
    for column in tab:
        for side in ("_max", "_min"):
            name = column.removeprefix("margin_").removesuffix(side)
            if column == f"margin_{name}{side}" and name in tab and name not in inputs:
                inputs.append(name)
    axes = plot_axes(d)
    iterations = run_dir / "iterations.csv"
    cells = [*tab.get("limiting", ()), *tab.get("lookahead_limiting", ())]
    cells += list(table(iterations)["limiting"]) if iterations.is_file() else []
    limited = any(n for cell in cells for n in cell.split(";"))
    assert len(axes) == len(inputs) + limited
    what = "inputs, bounds and limiting constraints" if limited else "inputs and bounds"
    assert axes[0]["title"].startswith(what)
    for ax, name in zip(axes, inputs, strict=False):
        u = num(tab, name)
        unit = m["info"].get("units", {}).get(name)
        assert ax["ylabel"] == (f"{name} ({unit})" if unit else name)
        assert_xy(labelled(ax, name), t, u)
        for side, sign in (("max", 1.0), ("min", -1.0)):
            if f"margin_{name}_{side}" not in tab:
                continue
            margin = num(tab, f"margin_{name}_{side}")
            bound = labelled(ax, f"{side} bound")
            assert_xy(bound, t, u + sign * margin, exact=False)
            active = np.isfinite(margin) & (margin <= 1e-9)
            marks = [ln for ln in ax["lines"] if ln["label"] == f"{side} bound active"]
            if active.any():
                assert_xy(marks[0], t[active], (u + sign * margin)[active], exact=False)
                assert marks[0]["marker"] == "|"
            else:
                assert not marks
    if not limited:  # nothing limited anything: no empty panel
        assert axes[-1]["ylabel"].split(" (")[0] == inputs[-1]
        assert axes[-1]["xlabel"] == "time t (s)"
        return d
    limit = axes[-1]
    assert (limit["xlabel"], limit["ylabel"]) == ("time t (s)", "limiting rows")
    assert limit["yticks"]["labels"] == rows
    np.testing.assert_array_equal(limit["yticks"]["values"], np.arange(len(rows)))
    index = {name: i for i, name in enumerate(rows)}
    marks = [ln for ln in limit["lines"] if not ln["label"].startswith(("candidates", "look"))]
    marks = [ln for ln in marks if ln["label"] != "the run's failing step"]
    expected = []
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    if iterations.is_file():
        it = table(iterations)
        T = num(it, "time_to_infeasibility")
        for k, cell in enumerate(it["limiting"]):
            ys = [index[n] for n in cell.split(";") if n in index]
            if ys:
                expected.append(([T[k] * dt] * len(ys), ys, "o"))
    elif "lookahead_limiting" in tab:
        for k, cell in enumerate(tab["lookahead_limiting"]):
            ys = [index[n] for n in cell.split(";") if n in index]
            if ys:
                expected.append(([t[k]] * len(ys), ys, "."))
    assert len(marks) == len(expected)
    for line, (xs, ys, marker) in zip(marks, expected, strict=True):
        assert_xy(line, xs, ys, exact=False)
        assert line["marker"] == marker
    failed = np.flatnonzero(~flag(tab, "feasible"))
    crosses = [ln for ln in limit["lines"] if ln["label"] == "the run's failing step"]
    if failed.size:
        k = int(failed[0])
        ys = [index[n] for n in tab["limiting"][k].split(";") if n in index]
        (cross,) = crosses
        assert_xy(cross, [t[k]] * len(ys), ys)
        assert (cross["marker"], cross["color"]) == ("x", rgba("k"))
        assert ys, "the failing step names its limiting rows"
    else:
        assert not crosses
    return d


# -- best_so_far.png ------------------------------------------------------------------------------


def check_best_so_far(run_dir: Path) -> dict[str, Any]:
    """best_so_far.png: per method, the median over seeds of the best objective found within
    each budget b of a log grid from 1 to the largest budget used (200 points), the 25–75 %
    band for methods with several seeds, the horizon dotted; each method's curve ends at the
    median of its seeds' objectives in compare.csv."""
    d = drawn(run_dir / "best_so_far.png")
    m = metrics(run_dir)
    tab = table(run_dir / "best_so_far.csv")
    used, best = num(tab, "budget_used"), num(tab, "best_objective")
    grid = np.geomspace(1.0, max(float(used.max()), 1.0), 200)
    (ax,) = plot_axes(d)
    assert ax["xscale"] == "log"
    charge = m["sensitivity_cost"]
    assert ax["xlabel"] == f"budget used (rollouts; a sensitivity pass charged {charge:.3g})"
    assert ax["ylabel"] == "best objective (time to infeasibility, then reward)"
    bands = list(of_type(ax, "FillBetweenPolyCollection"))
    compared = table(run_dir / "compare.csv")
    for i, method in enumerate(dict.fromkeys(tab["method"])):
        seeds = list(dict.fromkeys(s for mm, s in zip(tab["method"], tab["seed"], strict=True)
                                   if mm == method))  # fmt: skip
        curves = []
        for seed in seeds:
            rows = [k for k in range(len(used)) if (tab["method"][k], tab["seed"][k]) ==
                    (method, seed)]  # fmt: skip
            curve = []
            for b in grid:
                within = [k for k in rows if used[k] <= b]
                curve.append(best[within[-1]] if within else np.nan)
            curves.append(curve)
            final = [float(v) for mm, s, v in zip(compared["method"], compared["seed"],
                     compared["objective"], strict=True) if (mm, s) == (method, seed)]  # fmt: skip
            assert final == [max(best[rows])], (method, seed)
        stack = np.array(curves)
        with np.errstate(all="ignore"):
            q1, med, q3 = (np.nanpercentile(stack, q, axis=0) for q in (25, 50, 75))
        n = len(seeds)
        line = labelled(ax, f"{method} ({n} seed{'s' if n != 1 else ''})")
        assert_xy(line, grid, med, exact=False)
        assert line["color"] == rgba(CYCLE[i])
        if n > 1:
            band = bands.pop(0)
            vertices = np.concatenate(band["paths"])
            finite = np.isfinite(q1) & np.isfinite(q3)
            for x, lo, hi in zip(grid[finite], q1[finite], q3[finite], strict=True):
                at = vertices[np.isclose(vertices[:, 0], x, rtol=1e-12, atol=0)][:, 1]
                assert np.isclose(at, lo, atol=ATOL).any() and np.isclose(at, hi, atol=ATOL).any()
    assert not bands
    assert_xy(labelled(ax, "horizon"), [0, 1], [m["max_steps"]] * 2)
    return d


# -- robustness.png -------------------------------------------------------------------------------


def check_robustness(run_dir: Path) -> dict[str, Any]:
    """robustness.png: per θ label of robustness.csv (initial, adapted, robust, in file order),
    two empirical CDFs drawn as post-steps over t = k·dt, k = 0 … steps: the fraction of samples
    whose QP was infeasible at a step ≤ k (left), and whose true barrier was negative at a step
    ≤ k (right); the legend gives the value at the horizon in percent, which is one minus the
    feasible (safe) fraction of metrics.json."""
    d = drawn(run_dir / "robustness.png")
    m = metrics(run_dir)
    tab = table(run_dir / "robustness.csv")
    steps, dt = int(m["max_steps"]), float(m["dt"])
    k = np.arange(steps + 1)
    left, right = titled(d, "QP infeasible within t"), titled(d, "unsafe (h < 0) within t")
    for ax in (left, right):
        assert ax["xlabel"] == "time t (s)" and ax["ylabel"] == "fraction of samples"
        assert ax["ylim"] == (-0.02, 1.02)
    labels = list(dict.fromkeys(tab["theta"]))
    assert set(labels) == set(m["robustness"])
    for i, label in enumerate(labels):
        rows = [j for j, v in enumerate(tab["theta"]) if v == label]
        T = [int(tab["time_to_infeasibility"][j]) for j in rows]
        U = [int(tab["time_to_unsafe"][j]) for j in rows]
        infeasible = [sum(1 for t in T if t <= kk and t < steps) / len(T) for kk in k]
        unsafe = [sum(1 for u in U if u <= kk) / len(U) for kk in k]
        summary = m["robustness"][label]
        assert infeasible[-1] == pytest.approx(1 - summary["feasible_fraction"], abs=ATOL)
        assert unsafe[-1] == pytest.approx(1 - summary["safe_fraction"], abs=ATOL)
        for ax, key, frac in ((left, "infeasible", infeasible), (right, "unsafe", unsafe)):
            line = labelled(ax, f"{label}: {100 * frac[-1]:.1f} % {key}")
            assert_xy(line, k * dt, frac, exact=False)
            assert line["drawstyle"] == "steps-post" and line["color"] == rgba(CYCLE[i])
    return d


# -- the runs of every shipped config -------------------------------------------------------------

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
LF_SHORT = ("--set", "steps=40", "--set", "adaptation.horizon=4")
# name -> (command, config, options): every shipped config, every figure family, kept short
LF_BOUNDS = "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}"
CAR_3D = "sweep.axes={a: {values: [1, 3, 5]}, b: {values: [1, 2]}, car.x0: {values: [0.3, 0.5]}}"
LF_AXES = "sweep.axes={adaptation.horizon: {values: [0, 2]}, alpha3: {values: [0.1, 0.15, 0.3]}}"
RUNS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "car_run": ("run", "car.yaml", ()),
    "car_sweep": ("sweep", "car.yaml", ("--set", "sweep.axes.a.num=7",
                                        "--set", "sweep.axes.b.num=6")),
    "car_sweep_x0": ("sweep", "car.yaml", ("--set",
                     "sweep.axes={car.x0: {start: 0.1, stop: 0.9, num: 5}}")),
    "car_sweep_3d": ("sweep", "car.yaml", ("--set", CAR_3D)),
    "car_methods": ("compare", "car.yaml", ("--methods", "constant,random,rfggd", "--budget",
                    "15", "--seeds", "3", "--sensitivity-cost", "1")),
    "car_system_run": ("run", "car_system.yaml", ("--set", "adaptation.iterations=3")),
    "car_system_sweep": ("sweep", "car_system.yaml", ("--set", "sweep.axes.a.num=4", "--set",
                         "sweep.axes.b.num=3")),
    "lf_run": ("run", "leader_follower.yaml", LF_SHORT),
    "lf_compare": ("compare", "leader_follower.yaml", ("--horizons", "0,2,4", "--set",
                   "steps=40")),
    "lf_bounded": ("run", "leader_follower.yaml", ("--set", "steps=30", "--set",
                   "adaptation.horizon=3", "--set", LF_BOUNDS)),
    "lf_sweep": ("sweep", "leader_follower.yaml", ("--set", "steps=30", "--set", LF_AXES)),
    "lfs_run": ("run", "leader_follower_system.yaml", ("--set", "adaptation.method=none",
                "--set", "steps=100")),
    "lfs_sweep": ("sweep", "leader_follower_system.yaml", ("--set", "steps=30", "--set",
                  "adaptation.method=none")),
    "acc_run": ("run", "acc.yaml", ("--set", "controller.params.alpha=5", "--set", "steps=400",
                "--set", "adaptation.iterations=4", "--set", "adaptation.refine=2")),
    "acc_compare": ("compare", "acc.yaml", ("--horizons", "0,2", "--set", "steps=150", "--set",
                    "controller.params.alpha=5")),
    "acc_sweep": ("sweep", "acc.yaml", ("--set", "steps=400", "--set", "sweep.axes.alpha.num=4",
                  "--set", "sweep.axes.k.num=3")),
    "acc_filter_run": ("run", "acc_filter.yaml", ("--set", "steps=200", "--set",
                       "adaptation.iterations=3")),
    "di_run": ("run", "double_integrator.yaml", ("--set", "controller.params.p1=10", "--set",
               "controller.params.p2=3", "--set", "adaptation.method=none")),
    "di_adapt": ("run", "double_integrator.yaml", ("--set", "steps=200", "--set",
                 "adaptation.iterations=2")),
    "di_sweep": ("sweep", "double_integrator.yaml", ("--set", "steps=200", "--set",
                 "sweep.axes.p1.num=3", "--set", "sweep.axes.p2.num=3")),
    "acc_uncertain": ("run", "acc_uncertain.yaml", ("--set", "steps=400", "--set",
                      "adaptation.iterations=3", "--set", "adaptation.starts=4", "--set",
                      "adaptation.robust={samples: 3, iterations: 2, verify: 6}", "--set",
                      "uncertainty.samples=24")),
    "lf_uncertain": ("run", "leader_follower_uncertain.yaml", ("--set", "steps=60", "--set",
                     "adaptation.iterations=2", "--set", "adaptation.starts=0", "--set",
                     "adaptation.robust={samples: 2, iterations: 1, verify: 4, starts: 0}",
                     "--set", "uncertainty.samples=12")),
    "di_disc_run": ("run", "double_integrator_disc.yaml", ("--set", "steps=200", "--set",
                    "adaptation.iterations=2", "--set", "adaptation.starts=0", "--set",
                    "sweep.axes.p1.num=3", "--set", "sweep.axes.p2.num=3")),
    "acc_robust_run": ("run", "acc_robust.yaml", ("--set", "steps=320", "--set",
                       "adaptation.iterations=2", "--set", "adaptation.starts=0", "--set",
                       "sweep.axes.alpha.num=3", "--set", "sweep.axes.k.num=2", "--set",
                       "uncertainty.samples=8")),
}  # fmt: skip
FIGURE_SUFFIXES = (".png", ".gif")


def run_shipped(base: Path) -> dict[str, dict[str, Any]]:
    """Run every entry of RUNS through the CLI in this process into ``base/<name>``; returns per
    run its directory, what it printed, the drawn data and the bytes of every figure it
    wrote. (Progress bars are silent: the output is not a terminal.)"""
    from typer.testing import CliRunner

    from rfggd_cli.cli import app

    runner = CliRunner()
    out: dict[str, dict[str, Any]] = {}
    for name, (command, config, options) in RUNS.items():
        run_dir = base / name
        args = [command, str(CONFIGS / config), *options, "--out", str(run_dir)]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, (name, result.output, result.exception)
        figures = sorted(p for p in run_dir.iterdir() if p.suffix in FIGURE_SUFFIXES)
        out[name] = {
            "dir": run_dir,
            "stdout": result.stdout,
            "drawn": {p.name: drawn(p) for p in figures},
            "bytes": {p.name: p.read_bytes() for p in figures},
        }
    return out


# -- scene.gif -------------------------------------------------------------------------------------


def check_scene_gif(run_dir: Path, plane: tuple[str, str], heading: str | None) -> dict[str, Any]:
    """scene.gif: per frame the robot at the row of the frame's time (48 instants evenly over
    the run's finite rows, the last row at or before each), a triangle along the heading where
    the plane has one, the trail of the last fifth of the run behind it, the whole path faint,
    the first infeasible step crossed from its frame on, the time in the caption; in three
    frames the GIF's own pixel at the robot has the robot's colour."""
    d = drawn(run_dir / "scene.gif")
    tab = table(run_dir / "trajectory.csv")
    t, x, y = num(tab, "t"), num(tab, plane[0]), num(tab, plane[1])
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    rows = np.flatnonzero(ok)
    times = np.linspace(t[rows[0]], t[rows[-1]], min(48, rows.size))
    bad = [k for k in np.flatnonzero(~flag(tab, "feasible")) if ok[k]]
    trail = 0.2 * (t[rows[-1]] - t[rows[0]])
    assert d["kind"] == "gif" and d["fps"] == 12 and len(d["frames"]) == times.size
    for frame, when in zip(d["frames"], times, strict=True):
        row = int(rows[[k for k in range(rows.size) if t[rows[k]] <= when + 1e-9][-1]])
        assert frame["suptitle"] == f"t = {t[row]:.2f} s"
        (ax,) = frame["axes"]
        path, tail, robot, cross = [ln for ln in ax["lines"] if ln["label"] in (
            "path", "last part of the path", "robot", "first infeasible")]  # fmt: skip
        assert_xy(path, x[ok], y[ok])
        since = ok & (t >= t[row] - trail) & (np.arange(t.size) <= row)
        assert_xy(tail, x[since], y[since])
        assert_xy(robot, [x[row]], [y[row]])
        if heading is not None:
            assert robot["marker"] == (3, 0, math.degrees(num(tab, heading)[row]) - 90.0)
        shown = [k for k in bad[:1] if k <= row]
        assert_xy(cross, x[shown], y[shown])
    with Image.open(run_dir / "scene.gif") as image:
        for index in sorted({0, len(times) // 2, len(times) - 1}):
            image.seek(index)
            frame = d["frames"][index]
            (ax,) = frame["axes"]
            robot = next(ln for ln in ax["lines"] if ln["label"] == "robot")
            col, row = _pixel(frame, ax, d["dpi"], robot["x"][0], robot["y"][0])
            assert _near(image.convert("RGB"), col, row, (31, 119, 180), 40), (index, col, row)
    return d

"""Figures drawn from synthetic artifacts: files written, valid images, the data drawn
(:func:`rfggd_cli.plots.drawn`), and that record itself.

The car heatmap comes from the car's closed-form recursion (rfggd_cli.scenarios.car): the LP
max u s.t. 1 − a h₁ ≤ u ≤ c + b h₂ is feasible iff a h₁ + b h₂ ≥ 1 − c, and its solution is
u = c + b h₂.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from rfggd_cli import plots
from rfggd_cli.artifacts import write_csv_atomic, write_json_atomic
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots import car, drawn, heatmap, iterates, leader_follower, style
from tests import figures as fig

C, X0, DT, STEPS = 0.3, 0.5, 0.01, 150
CAR_INFO = {"c": C, "x0": X0, "gap_closes_at": 1 / (1 - C)}
LF_INFO = {"fov_deg": 60.0, "s_min": 0.3, "s_max": 3.0}
LF_COLUMNS = [
    "step", "t", "x", "y", "psi", "leader_x", "leader_y", "v", "omega", "delta", "h1",
    "h2", "h3", "V", "margin_0", "margin_1", "margin_2", "margin_3", "reward", "k",
    "alpha1", "alpha2", "alpha3", "feasible",
]  # fmt: skip


# -- synthetic artifacts ---------------------------------------------------------------------


def car_rollout(a: float, b: float, x0: float = X0, steps: int = STEPS) -> list[list]:
    """trajectory.csv rows of the car LP; the last row is the first infeasible step, if any."""
    rows, x = [], x0
    for k in range(steps):
        t = k * DT
        h1, h2 = x - t, 1 + C * t - x
        feasible = a * h1 + b * h2 >= 1 - C
        u = C + b * h2 if feasible else math.nan
        margins = (u - (1 - a * h1), C + b * h2 - u)
        rows.append([k, t, x, u, h1, h2, *margins, a, b, feasible, t, 1 + C * t])
        if not feasible:
            break
        x += DT * u
    return rows


def car_tti(a: float, b: float, x0: float = X0) -> int:
    """Time to infeasibility (steps) of the car: the first infeasible step, or STEPS."""
    rows = car_rollout(a, b, x0)
    return rows[-1][0] if not rows[-1][-3] else STEPS


CAR_COLUMNS = [
    "step", "t", "x", "u", "h1", "h2", "margin_0", "margin_1", "a", "b", "feasible",
    "rear", "front",
]  # fmt: skip


def write_car_trajectory(path: Path, a: float, b: float) -> Path:
    write_csv_atomic(path, CAR_COLUMNS, car_rollout(a, b))
    return path


def write_car_heatmap(path: Path, a_values: Sequence[float], b_values: Sequence[float]) -> Path:
    rows = []
    for a in a_values:
        for b in b_values:
            tti = car_tti(a, b)
            rows.append([a, b, tti, tti == STEPS])
    write_csv_atomic(path, ["a", "b", "time_to_infeasibility", "feasible"], rows)
    return path


def write_iterations(path: Path) -> Path:
    """Four accepted iterates and two rejected candidates, the last rejected one NaN."""
    columns = [
        "iteration", "candidate", "a", "b", "time_to_infeasibility", "case", "accepted",
        "trust_radius", "objective", "reward_sum",
    ]  # fmt: skip
    path_ab = [(3.0, 1.0), (3.4, 1.8), (3.9, 2.9), (4.2, 4.1)]
    rows = [[0, 0, 3.0, 1.0, car_tti(3.0, 1.0), 2, True, 0.5, 0.0, math.nan]]
    for i, (a, b) in enumerate(path_ab[1:], start=1):
        if i == 2:
            rows.append([i, 0, a + 1.0, b + 1.0, 20, 2, False, 1.0, 0.0, math.nan])
            rows.append([i, 1, math.nan, math.nan, math.nan, 2, False, 0.5, 0.0, math.nan])
        rows.append([i, 2, a, b, car_tti(a, b), 2, True, 0.5, 0.0, math.nan])
    write_csv_atomic(path, columns, rows)
    return path


def lf_rows(lag: float, steps: int = 200, dt: float = 0.01) -> list[list]:
    """A follower trailing the leader by ``lag`` m along x; the last step infeasible."""
    rows = []
    for k in range(steps):
        t = k * dt
        lx, ly = 1 + t, 12 / (4 * np.pi) * (1 - np.cos(4 * np.pi * t))
        x, y = lx - lag, 0.2 + 0.8 * ly
        psi = math.atan2(ly - y, lx - x)
        s = math.hypot(lx - x, ly - y)
        h1, h2 = (9 - s**2) / (9 - 0.09), (s**2 - 0.09) / (9 - 0.09)
        h3 = 1.0 - 0.1 * abs(math.sin(3 * t))
        reward = -math.log(sum(math.exp(-10 * h) for h in (h1, h2, h3))) / 10
        v, omega = (math.nan, math.nan) if k == steps - 1 else (1.0 + 0.2 * lag, math.sin(t))
        rows.append(
            [k, t, x, y, psi, lx, ly, v, omega, 0.0, h1, h2, h3, (s - 1.65) ** 2,
             0.1, 0.2, 0.3, 0.4, reward, 0.1, 0.15, 0.15, 0.15, k < steps - 1]
        )  # fmt: skip
    return rows


def write_lf_trajectory(path: Path, lag: float) -> Path:
    write_csv_atomic(path, LF_COLUMNS, lf_rows(lag))
    return path


def car_metrics(**extra) -> dict:
    return {
        "scenario": "car", "max_steps": STEPS, "time_to_infeasibility": 91, "dt": DT,
        "info": CAR_INFO, "param_names": ["a", "b"], **extra,
    }  # fmt: skip


def assert_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 0
    with Image.open(path) as image:
        assert image.format == "PNG"
        assert image.size[0] > 100 and image.size[1] > 100


@pytest.fixture(autouse=True)
def no_open_figures():
    yield
    assert plt.get_fignums() == [], "a figure was left open"


@pytest.fixture
def heatmap_csv(tmp_path: Path) -> Path:
    return write_car_heatmap(
        tmp_path / "heatmap.csv", np.linspace(0.5, 6.0, 12), np.linspace(0.5, 5.0, 9)
    )


# -- the synthetic data itself ---------------------------------------------------------------


def test_car_recursion_matches_reference_values() -> None:
    assert car_tti(3.0, 1.0) == 91
    assert car_tti(0.2, 4.5, x0=0.1) == 43
    assert car_tti(100.0, 100.0) == 142


# -- heatmap ---------------------------------------------------------------------------------


def test_heatmap_grid_is_the_csv(heatmap_csv: Path) -> None:
    names, (a_values, b_values), values = heatmap.heatmap_grid(heatmap_csv)
    assert names == ["a", "b"]
    assert values.shape == (12, 9)
    for i, a in enumerate(a_values):
        for j, b in enumerate(b_values):
            assert values[i, j] == car_tti(a, b)
    assert np.unique(values).size > 3  # the map is not trivial


def test_heatmap_grid_ignores_row_order_and_marks_missing_cells(tmp_path: Path) -> None:
    rows = [[2.0, 10.0, 7, True], [1.0, 20.0, 5, True], [1.0, 10.0, 3, True]]
    path = tmp_path / "h.csv"
    write_csv_atomic(path, ["a", "b", "time_to_infeasibility", "feasible"], rows)
    _, (a_values, b_values), values = heatmap.heatmap_grid(path)
    assert a_values.tolist() == [1.0, 2.0] and b_values.tolist() == [10.0, 20.0]
    np.testing.assert_array_equal(values, [[3, 5], [7, np.nan]])


def test_drawn_mesh_is_the_data(heatmap_csv: Path) -> None:
    names, axis_values, values = heatmap.heatmap_grid(heatmap_csv)
    fig, ax = plt.subplots()
    try:
        mesh = heatmap.draw_heatmap_mesh(ax, names, axis_values, values, vmax=STEPS)
        drawn = np.ma.getdata(mesh.get_array()).reshape(len(axis_values[1]), len(axis_values[0]))
        np.testing.assert_array_equal(drawn, values.T)
        x_edges = mesh.get_coordinates()[0, :, 0]
        np.testing.assert_allclose((x_edges[1:] + x_edges[:-1]) / 2, axis_values[0])
    finally:
        plt.close(fig)


def test_plot_heatmap_writes_png(heatmap_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / "heatmap.png"
    assert heatmap.plot_heatmap(heatmap_csv, out, title="car", max_steps=STEPS) == out
    assert_png(out)
    d = drawn(out)
    fig.assert_image_size(out, d)
    (ax,) = fig.plot_axes(d)
    assert (ax["title"], ax["xlabel"], ax["ylabel"]) == ("car", "a (1/s)", "b (1/s)")
    fig.check_mesh(ax, heatmap_csv, ["a", "b"], vmax=STEPS)
    (mesh,) = fig.of_type(ax, "QuadMesh")
    a_values, b_values = np.linspace(0.5, 6.0, 12), np.linspace(0.5, 5.0, 9)
    for i, a in enumerate(a_values):  # the closed form, not the CSV: cell (b_j, a_i)
        for j, b in enumerate(b_values):
            assert mesh["array"].reshape(9, 12)[j, i] == car_tti(a, b)
    (bar,) = fig.colorbars(d)
    assert bar["ylabel"] == "steps until infeasible"


def test_drawn_describes_the_file_on_disk(heatmap_csv: Path, tmp_path: Path) -> None:
    """Replaced by a redraw, kept by a failed one (which wrote nothing), refused once the file
    was removed or replaced by something else."""
    out = tmp_path / "h.png"
    with pytest.raises(KeyError, match="no figure drawn"):
        drawn(out)
    heatmap.plot_heatmap(heatmap_csv, out, max_steps=STEPS)
    first = drawn(out)
    first["axes"].clear()  # a copy: the record is not changed through it
    assert drawn(out)["axes"][0]["title"] == "time to infeasibility"
    heatmap.plot_heatmap(heatmap_csv, out, title="again", max_steps=STEPS)
    assert drawn(out)["axes"][0]["title"] == "again"
    before = out.read_bytes()
    bad = tmp_path / "bad.csv"
    write_csv_atomic(bad, ["a", "b"], [[1.0, 2.0]])
    with pytest.raises(ConfigError):
        heatmap.plot_heatmap(bad, out)
    assert out.read_bytes() == before  # the failed redraw did not replace the file ...
    assert drawn(out)["axes"][0]["title"] == "again"  # ... which is still what it describes
    out.write_bytes(before + b"\0")  # replaced by something rfggd did not draw
    with pytest.raises(KeyError, match="removed or replaced"):
        drawn(out)
    heatmap.plot_heatmap(heatmap_csv, out, max_steps=STEPS)
    out.unlink()
    with pytest.raises(KeyError, match="removed or replaced"):
        drawn(out)


def test_drawn_keeps_at_most_max_drawn_figures(
    heatmap_csv: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rfggd_cli import figure_records

    monkeypatch.setattr(figure_records, "MAX_DRAWN", 2)  # where the records are kept
    # a store of its own: the session's records (shipped_runs, checked later) stay as they are
    monkeypatch.setattr(figure_records, "_DRAWN", {})
    outs = [tmp_path / f"h{i}.png" for i in range(3)]
    for out in outs:
        heatmap.plot_heatmap(heatmap_csv, out, max_steps=STEPS)
    with pytest.raises(KeyError):
        drawn(outs[0])  # the oldest record went first
    assert all(drawn(out)["kind"] == "png" for out in outs[1:])


def test_plot_heatmap_one_and_three_axes(tmp_path: Path) -> None:
    one = tmp_path / "one.csv"
    write_csv_atomic(
        one, ["car.x0", "time_to_infeasibility", "feasible"],
        [[x0, car_tti(3.0, 1.0, x0), False] for x0 in np.linspace(0.1, 0.9, 9)],
    )  # fmt: skip
    three = tmp_path / "three.csv"
    rows = [
        [a, b, x0, car_tti(a, b, x0), False]
        for a in (1.0, 2.0, 3.0) for b in (1.0, 2.0) for x0 in (0.1, 0.5)
    ]  # fmt: skip
    write_csv_atomic(three, ["a", "b", "car.x0", "time_to_infeasibility", "feasible"], rows)
    assert_png(heatmap.plot_heatmap(one, tmp_path / "one.png", max_steps=STEPS))
    assert_png(heatmap.plot_heatmap(three, tmp_path / "three.png"))
    names, _, values = heatmap.heatmap_grid(three)
    assert names == ["a", "b", "car.x0"] and values.shape == (3, 2, 2)
    (line_ax,) = fig.plot_axes(drawn(tmp_path / "one.png"))
    x0s = np.linspace(0.1, 0.9, 9)
    line = fig.labelled(line_ax, "time to infeasibility")
    fig.assert_xy(line, x0s, [car_tti(3.0, 1.0, x0) for x0 in x0s])
    fig.assert_xy(fig.labelled(line_ax, "horizon"), [0, 1], [STEPS, STEPS])
    assert (line_ax["xlabel"], line_ax["ylabel"]) == ("car.x0 (m)", "steps until infeasible")
    (plane_ax,) = fig.plot_axes(drawn(tmp_path / "three.png"))
    assert plane_ax["title"] == "time to infeasibility (at car.x0 = 0.1)"
    fig.check_mesh(plane_ax, three, ["a", "b"], vmax=None, fixed={"car.x0": 0.1})
    (mesh,) = fig.of_type(plane_ax, "QuadMesh")
    expected = [[car_tti(a, b, 0.1) for a in (1.0, 2.0, 3.0)] for b in (1.0, 2.0)]
    np.testing.assert_array_equal(mesh["array"].reshape(2, 3), expected)


def test_heatmap_with_nan_and_categorical_axis(tmp_path: Path) -> None:
    path = tmp_path / "h.csv"
    rows = [
        [a, mode, math.nan if a == 2.0 else 10 * a, "true"]
        for a in (1.0, 2.0, 3.0) for mode in ("fast", "slow")
    ]  # fmt: skip
    write_csv_atomic(path, ["a", "solver.mode", "time_to_infeasibility", "feasible"], rows)
    assert_png(heatmap.plot_heatmap(path, tmp_path / "h.png"))
    (ax,) = fig.plot_axes(drawn(tmp_path / "h.png"))
    assert ax["yticks"]["labels"] == ["fast", "slow"]  # categories in order of appearance
    np.testing.assert_array_equal(ax["yticks"]["values"], [0.0, 1.0])
    (mesh,) = fig.of_type(ax, "QuadMesh")
    np.testing.assert_array_equal(
        mesh["array"].reshape(2, 3), [[10.0, np.nan, 30.0], [10.0, np.nan, 30.0]]
    )  # the NaN cells stay NaN (drawn grey), never 0
    assert mesh["clim"] == (0.0, 30.0)


def test_heatmap_without_the_tti_column_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "h.csv"
    write_csv_atomic(path, ["a", "b"], [[1.0, 2.0]])
    with pytest.raises(ConfigError, match="time_to_infeasibility"):
        heatmap.plot_heatmap(path, tmp_path / "h.png")


# -- car trajectories and iterates -----------------------------------------------------------


def test_plot_car_trajectories(tmp_path: Path) -> None:
    slow = write_car_trajectory(tmp_path / "slow.csv", 3.0, 1.0)
    fast = write_car_trajectory(tmp_path / "fast.csv", 100.0, 100.0)
    out = tmp_path / "traj.png"
    pairs = [("a = 3, b = 1", slow), ("a = b = 100", fast)]
    assert car.plot_car_trajectories(pairs, out, c=C) == out
    assert_png(out)
    (ax,) = fig.plot_axes(drawn(out))
    for label, (a, b) in (("a = 3, b = 1", (3.0, 1.0)), ("a = b = 100", (100.0, 100.0))):
        rows = car_rollout(a, b)  # 91 and 142 feasible steps, then the failing one
        line = fig.labelled(ax, f"{label}, infeasible at step {len(rows) - 1}")
        fig.assert_xy(line, [r[1] for r in rows], [r[2] for r in rows])
    assert not ax["texts"]  # the failing steps are named in the legend, not over the lines
    (legend,) = drawn(out)["legends"]
    assert legend[-2:] == ["a = 3, b = 1, infeasible at step 91",
                           "a = b = 100, infeasible at step 142"]  # fmt: skip


def test_car_trajectory_with_nan_rows_does_not_crash(tmp_path: Path) -> None:
    rows = car_rollout(3.0, 1.0)
    rows[10][2] = math.nan  # a missing state
    rows[-1][2] = math.nan  # no state at the infeasible step
    path = tmp_path / "nan.csv"
    write_csv_atomic(path, CAR_COLUMNS, rows)
    assert_png(car.plot_car_trajectories([("θ", path)], tmp_path / "nan.png", c=C))
    (ax,) = fig.plot_axes(drawn(tmp_path / "nan.png"))
    line = fig.labelled(ax, "θ, infeasible at step 91")
    assert np.isnan(line["y"][10]) and np.isnan(line["y"][-1])  # drawn as gaps, not zeros
    (cross,) = [ln for ln in fig.unlabelled(ax) if ln["marker"] == "x"]
    fig.assert_xy(cross, [rows[-2][1]], [rows[-2][2]])  # the last finite state


def test_plot_iterates_and_tti(tmp_path: Path, heatmap_csv: Path) -> None:
    iterations = write_iterations(tmp_path / "iterations.csv")
    with_map = iterates.plot_iterates(iterations, tmp_path / "it.png", heatmap_csv=heatmap_csv)
    bare = iterates.plot_iterates(iterations, tmp_path / "bare.png")
    tti = iterates.plot_tti_vs_iteration(iterations, tmp_path / "tti.png", max_steps=142)
    assert (with_map, bare, tti) == (
        tmp_path / "it.png",
        tmp_path / "bare.png",
        tmp_path / "tti.png",
    )
    for path in (with_map, bare, tti):
        assert_png(path)
    accepted = [(3.0, 1.0), (3.4, 1.8), (3.9, 2.9), (4.2, 4.1)]
    for path, background in ((with_map, True), (bare, False)):
        ax = fig.plot_axes(drawn(path))[0]
        xy = np.array(accepted)
        fig.assert_xy(fig.labelled(ax, "accepted iterate"), xy[:, 0], xy[:, 1])
        fig.assert_xy(fig.labelled(ax, "start θ₀"), [3.0], [1.0])
        fig.assert_xy(fig.labelled(ax, "end"), [4.2], [4.1])
        fig.assert_xy(fig.labelled(ax, "rejected candidate"), [4.9, np.nan], [3.9, np.nan])
        arrows = [(t["xytext"], t["xy"]) for t in ax["texts"] if t["arrow"]]
        assert arrows == list(itertools.pairwise(accepted))
        assert bool(fig.of_type(ax, "QuadMesh")) == background
    fig.check_mesh(fig.plot_axes(drawn(with_map))[0], heatmap_csv, ["a", "b"], vmax=None)
    (ax,) = fig.plot_axes(drawn(tti))
    line = fig.labelled(ax, "accepted iterate")
    fig.assert_xy(line, [0, 1, 2, 3], [car_tti(a, b) for a, b in accepted])
    assert line["drawstyle"] == "steps-post"
    fig.assert_xy(fig.labelled(ax, "rejected candidate"), [2, 2], [20, np.nan])
    fig.assert_xy(fig.labelled(ax, "physical limit"), [0, 1], [142, 142])
    assert ax["ylim"] == (-0.04 * 142, 1.08 * 142)  # a candidate with T = 0 drawn whole


def test_iterates_of_one_global_start(tmp_path: Path) -> None:
    """With several starts in iterations.csv the path is that of ``start`` alone."""
    columns = ["iteration", "candidate", "a", "b", "time_to_infeasibility", "accepted", "start"]
    rows = [
        [0, 0, 3.0, 1.0, 91, False, 0],  # θ₀, not refined
        [0, 0, 8.0, 8.0, 120, True, 1],
        [0, 0, 20.0, 2.0, 110, True, 2],
        [1, 1, 10.0, 9.0, 130, True, 1],
        [1, 1, 25.0, 3.0, 118, True, 2],
        [2, 1, 12.0, 11.0, 125, False, 1],
        [2, 2, 11.0, 10.0, 135, True, 1],
    ]
    path = tmp_path / "iterations.csv"
    write_csv_atomic(path, columns, rows)
    iterates.plot_iterates(path, tmp_path / "it.png", start=1)
    iterates.plot_tti_vs_iteration(path, tmp_path / "tti.png", start=1)
    (ax,) = fig.plot_axes(drawn(tmp_path / "it.png"))
    fig.assert_xy(fig.labelled(ax, "accepted iterate"), [8, 10, 11], [8, 9, 10])
    fig.assert_xy(fig.labelled(ax, "start (global start 1)"), [8], [8])
    others = fig.labelled(ax, "other candidate (rejected, other starts)")
    fig.assert_xy(others, [3, 20, 25, 12], [1, 2, 3, 11])
    assert [(t["xytext"], t["xy"]) for t in ax["texts"]] == [((8, 8), (10, 9)), ((10, 9), (11, 10))]
    (ax,) = fig.plot_axes(drawn(tmp_path / "tti.png"))
    fig.assert_xy(fig.labelled(ax, "accepted iterate"), [0, 1, 2], [120, 130, 135])


def test_accepted_rows_form_the_path(tmp_path: Path) -> None:
    from rfggd_cli.artifacts import read_csv

    table = read_csv(write_iterations(tmp_path / "iterations.csv"))
    accepted, rejected = iterates._accepted_rows(table)
    assert [table["iteration"][i] for i in accepted] == ["0", "1", "2", "3"]
    assert len(rejected) == 2


def test_iterates_far_beyond_the_map_get_a_log_axis() -> None:
    edges = np.linspace(0.05, 5.05, 31)
    assert iterates._needs_log(np.array([3.0, 8.0, 40.0, 100.0]), edges)
    assert not iterates._needs_log(np.array([3.0, 3.4, 4.2]), edges)
    assert not iterates._needs_log(np.array([3.0, 100.0]), np.linspace(-0.1, 5.0, 31))
    assert iterates._needs_log(np.array([3.0, 100.0, np.nan]), None)
    assert not iterates._needs_log(np.array([3.0, 4.2]), None)


@pytest.mark.parametrize(
    ("mathtext", "plain"),
    [
        (r"$\mathdefault{10^{-1}}$", "10⁻¹"),
        (r"$\mathdefault{10^{0}}$", "10⁰"),
        (r"$\mathdefault{10^{12}}$", "10¹²"),
        (r"$\mathdefault{2\times10^{-3}}$", "2×10⁻³"),
        (r"$\mathdefault{0.5}$", "0.5"),
        ("", ""),
        ("a (1/s)", "a (1/s)"),
    ],
)
def test_log_axis_labels_are_plain_text(mathtext: str, plain: str) -> None:
    assert style.plain_power_label(mathtext) == plain


def test_log_scaled_axes_label_the_ticks_matplotlib_labels_without_mathtext() -> None:
    from matplotlib.figure import Figure
    from matplotlib.ticker import LogFormatterSciNotation

    fig = Figure()
    ours, theirs = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for ax in (ours, theirs):
        ax.plot([0.05, 100.0], [0.3, 0.9])
    style.log_scale(ours, "x")
    style.log_scale(ours, "y")
    theirs.set_xscale("log")
    theirs.set_yscale("log")
    fig.canvas.draw()
    for axis, reference in ((ours.xaxis, theirs.xaxis), (ours.yaxis, theirs.yaxis)):
        assert isinstance(reference.get_major_formatter(), LogFormatterSciNotation)
        for get in ("get_majorticklabels", "get_minorticklabels"):
            labels = [t.get_text() for t in getattr(axis, get)()]
            expected = [style.plain_power_label(t.get_text()) for t in getattr(reference, get)()]
            assert labels == expected
            assert not any("$" in label for label in labels)
    assert "10⁻¹" in [t.get_text() for t in ours.xaxis.get_majorticklabels()]
    assert "2×10⁻¹" in [t.get_text() for t in ours.yaxis.get_minorticklabels()]  # < 1 decade


# -- leader-follower -------------------------------------------------------------------------


def test_leader_follower_panels_and_gif(tmp_path: Path) -> None:
    near = write_lf_trajectory(tmp_path / "near.csv", 1.0)
    far = write_lf_trajectory(tmp_path / "far.csv", 2.0)
    pairs = [("constant (H=0)", near), ("adaptive (H=30)", far)]
    out = tmp_path / "panels.png"
    assert leader_follower.plot_leader_follower_panels(pairs, out, fov_deg=60.0, s_max=3.0) == out
    assert_png(out)
    gif = tmp_path / "follow.gif"
    assert (
        leader_follower.animate_leader_follower(pairs, gif, fov_deg=60.0, s_max=3.0, frames=6)
        == gif
    )
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames > 1
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]
    geometry = {"info": {**LF_INFO, "s_min": 0.0}}  # the plot functions' default s_min
    fig.check_lf_panels(out, pairs, geometry)
    d = fig.check_follow_gif(gif, pairs, geometry, frames=6, pixels=6)
    assert d["fps"] == 15
    assert [f["suptitle"] for f in d["frames"]] == [
        f"t = {t:.2f} s" for t in np.linspace(0.0, 1.99, 6)
    ]
    for frame in d["frames"]:  # the follower trails the leader by 1 m and 2 m along x
        for ax, lag in zip(frame["axes"], (1.0, 2.0), strict=True):
            _, _, follower, leader, _ = ax["lines"]
            assert leader["x"][0] - follower["x"][0] == pytest.approx(lag, abs=1e-12)


def test_leader_follower_without_finite_states_is_a_config_error(tmp_path: Path) -> None:
    rows = lf_rows(1.0, steps=3)
    for row in rows:
        row[2] = math.nan
    path = tmp_path / "bad.csv"
    write_csv_atomic(path, LF_COLUMNS, rows)
    with pytest.raises(ConfigError, match="finite"):
        leader_follower.plot_leader_follower_panels(
            [("x", path)], tmp_path / "bad.png", fov_deg=60, s_max=3
        )


# -- redraw ----------------------------------------------------------------------------------


def names_of(paths: list[Path]) -> list[str]:
    for path in paths:
        assert path.is_file() and path.stat().st_size > 0
    return sorted(path.name for path in paths)


def test_redraw_sweep_directory(tmp_path: Path) -> None:
    write_car_heatmap(tmp_path / "heatmap.csv", [1.0, 2.0, 3.0], [1.0, 2.0])
    write_json_atomic(
        tmp_path / "metrics.json",
        {"scenario": "car", "max_steps": STEPS, "info": CAR_INFO, "axes": ["a", "b"]},
    )
    assert names_of(plots.redraw(tmp_path)) == ["heatmap.png"]


def test_redraw_car_adaptation_run(tmp_path: Path) -> None:
    write_car_trajectory(tmp_path / "trajectory_initial.csv", 3.0, 1.0)
    write_car_trajectory(tmp_path / "trajectory.csv", 4.2, 4.1)
    write_iterations(tmp_path / "iterations.csv")
    write_car_heatmap(tmp_path / "heatmap.csv", [1.0, 3.0, 5.0], [1.0, 3.0, 5.0])
    metrics = car_metrics(
        initial_time_to_infeasibility=91, final_time_to_infeasibility=car_tti(4.2, 4.1),
        time_to_infeasibility=car_tti(4.2, 4.1),  # the final θ's run is trajectory.csv
        params_initial={"a": 3.0, "b": 1.0}, params_final={"a": 4.2, "b": 4.1},
    )  # fmt: skip
    write_json_atomic(tmp_path / "metrics.json", metrics)
    assert names_of(plots.redraw(tmp_path)) == [
        "iterates.png", "trajectory.png", "tti_vs_iteration.png"
    ]  # fmt: skip


def test_redraw_car_run_without_metrics(tmp_path: Path) -> None:
    write_car_trajectory(tmp_path / "trajectory.csv", 3.0, 1.0)
    # no metrics.json: the scenario comes from config.yaml ...
    (tmp_path / "config.yaml").write_text("scenario: car\ndt: 0.01\nsteps: 150\n")
    assert names_of(plots.redraw(tmp_path)) == ["trajectory.png"]
    # ... and without either the generic figures are drawn
    (tmp_path / "config.yaml").unlink()
    assert names_of(plots.redraw(tmp_path)) == ["barriers.png", "trajectory.png"]


def test_redraw_leader_follower_run(tmp_path: Path) -> None:
    write_lf_trajectory(tmp_path / "trajectory.csv", 1.5)
    write_json_atomic(
        tmp_path / "metrics.json",
        {"scenario": "leader_follower", "max_steps": 200, "time_to_infeasibility": 199,
         "dt": 0.01, "info": LF_INFO, "param_names": ["k", "alpha1", "alpha2", "alpha3"]},
    )  # fmt: skip
    assert names_of(plots.redraw(tmp_path)) == ["leader_follower.png"]


def test_redraw_compare_directory(tmp_path: Path) -> None:
    columns = [
        "horizon", "feasible_steps", "reward_sum", "reward_mean", "min_barrier",
        "wall_seconds",
    ]  # fmt: skip
    write_csv_atomic(
        tmp_path / "horizons.csv", columns,
        [[h, 199, 10.0 + h, 0.05, 0.1, 1.0] for h in (0, 5, 30)],
    )  # fmt: skip
    for h, lag in ((0, 2.2), (5, 1.8), (30, 1.4)):
        write_lf_trajectory(tmp_path / f"trajectory_H{h}.csv", lag)
    write_json_atomic(
        tmp_path / "metrics.json",
        {"scenario": "leader_follower", "horizons": [0, 5, 30], "info": LF_INFO},
    )
    written = plots.redraw(tmp_path)
    assert names_of(written) == ["compare_follow.gif", "compare_panels.png"]
    with Image.open(tmp_path / "compare_follow.gif") as image:
        assert image.n_frames > 1


def test_redraw_empty_directory_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no artifacts to plot"):
        plots.redraw(tmp_path)


def test_redraw_unknown_scenario_gets_the_generic_figures(tmp_path: Path) -> None:
    write_csv_atomic(
        tmp_path / "trajectory.csv",
        ["step", "t", "z", "u", "h", "margin_cbf_h", "feasible", "status"],
        [
            [0, 0.0, 1.0, 0.5, 0.2, 0.1, True, "optimal"],
            [1, 0.1, 1.1, 0.4, 0.1, 0.0, True, "optimal"],
        ],
    )
    write_json_atomic(tmp_path / "metrics.json", {"scenario": "pendulum", "max_steps": 2})
    assert names_of(plots.redraw(tmp_path)) == ["barriers.png", "trajectory.png"]

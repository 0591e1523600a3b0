"""Every figure of every shipped config draws its artifacts, and ``rfggd plot`` redraws it.

Short runs of each shipped config (``tests.figures.RUNS``, through the CLI in this process)
write their directories; the drawn data of each figure (:func:`rfggd_cli.plots.drawn`) is
compared with the CSV and JSON files it was drawn from by the checkers of
:mod:`tests.figures`, then every figure is deleted, redrawn by ``rfggd plot DIR`` and compared
with the original, drawn data and bytes.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.plots import drawn
from rfggd_cli.rundir import FIGURE_FILES
from tests import figures as fig
from tests.layout import layout_problems

RUNS = list(fig.RUNS)


def runs_with(shipped_runs: dict, figure: str) -> list[str]:
    return [name for name in RUNS if figure in shipped_runs[name]["drawn"]]


# -- the matrix covers every shipped config and every figure family ---------------------------


def test_every_shipped_config_and_figure_family_is_covered(shipped_runs: dict) -> None:
    shipped = sorted(p.name for p in fig.CONFIGS.glob("*.yaml"))
    assert sorted({config for _, config, _ in fig.RUNS.values()}) == shipped
    written = {name for run in shipped_runs.values() for name in run["drawn"]}
    assert written == {
        "heatmap.png", "iterates.png", "tti_vs_iteration.png", "trajectory.png",
        "barriers.png", "bounds.png", "best_so_far.png", "leader_follower.png",
        "compare_panels.png", "follow.gif", "compare_follow.gif", "robustness.png", "scene.png",
        "scene.gif",
    }  # fmt: skip
    # the generic figures are drawn for the scenarios without figures of their own
    for name in ("car_system_run", "lfs_run", "acc_run", "di_run"):
        assert {"trajectory.png", "barriers.png"} <= set(shipped_runs[name]["drawn"])


def test_every_figure_a_run_draws_is_a_name_prepare_output_dir_keeps_free(
    shipped_runs: dict,
) -> None:
    """rundir.FIGURE_FILES: the figure names --overwrite and --resume refuse to write over
    when a file of the user's has them (tests/test_hostile.py)."""
    written = {name for run in shipped_runs.values() for name in run["drawn"]}
    assert written == set(FIGURE_FILES)


@pytest.mark.parametrize("name", RUNS)
def test_every_figure_file_is_what_was_drawn(shipped_runs: dict, name: str) -> None:
    run = shipped_runs[name]
    assert run["drawn"], name
    for figure, drawing in run["drawn"].items():
        assert drawing["kind"] == Path(figure).suffix[1:]
        fig.assert_image_size(run["dir"] / figure, drawing)


# -- each family against its artifacts ---------------------------------------------------------

HEATMAP_LABELS = {
    "car_sweep": ("a (1/s)", "b (1/s)"),
    "car_sweep_x0": ("car.x0 (m)",),
    "car_sweep_3d": ("a (1/s)", "b (1/s)"),
    "car_system_sweep": ("a (1/s)", "b (1/s)"),
    "lfs_sweep": ("alpha3 (1/s)", "alpha1 (1/s)"),
    "lf_sweep": ("adaptation.horizon (steps)", "alpha3 (1/s)"),
    "acc_sweep": ("alpha (1/s)", "k (1/s)"),
    "di_sweep": ("p1 (1/s)", "p2 (1/s)"),
}


@pytest.mark.parametrize("name", list(HEATMAP_LABELS))
def test_heatmap_is_heatmap_csv(shipped_runs: dict, name: str) -> None:
    run_dir = shipped_runs[name]["dir"]
    fig.check_heatmap(run_dir, HEATMAP_LABELS[name])


def test_log_and_three_axis_sweeps_are_drawn_as_such(shipped_runs: dict) -> None:
    acc = fig.plot_axes(drawn_of(shipped_runs, "acc_sweep", "heatmap.png"))[0]
    assert (acc["xscale"], acc["yscale"]) == ("log", "log")  # scale: log in configs/acc.yaml
    three = fig.plot_axes(drawn_of(shipped_runs, "car_sweep_3d", "heatmap.png"))[0]
    assert three["title"].endswith("(at car.x0 = 0.3)")


@pytest.mark.parametrize("name", ["car_run", "car_system_run", "acc_run", "di_adapt"])
def test_iterates_are_iterations_csv(shipped_runs: dict, name: str) -> None:
    fig.check_iterates(shipped_runs[name]["dir"])
    fig.check_tti(shipped_runs[name]["dir"])


def test_iterates_of_a_run_with_global_starts_follow_the_chosen_start(shipped_runs: dict) -> None:
    """configs/acc.yaml draws 16 Sobol starts (2 refined here): the path is the chosen start's
    only."""
    run_dir = shipped_runs["acc_run"]["dir"]
    m = fig.metrics(run_dir)
    tab = fig.table(run_dir / "iterations.csv")
    refined = {s for s, a, i in zip(tab["start"], tab["accepted"], tab["iteration"], strict=True)
               if a == "true" and i == "0"}  # fmt: skip
    assert len(refined) == 2 and m["start"] > 0
    ax = fig.plot_axes(drawn_of(shipped_runs, "acc_run", "iterates.png"))[0]
    path = fig.labelled(ax, "accepted iterate")
    assert path["x"].size == sum(1 for s, a in zip(tab["start"], tab["accepted"], strict=True)
                                 if a == "true" and s == str(m["start"]))  # fmt: skip
    per = m["time_to_infeasibility_per_iteration"]
    assert per[0] == m["initial_time_to_infeasibility"] == 303


def test_car_trajectory_is_the_trajectories(shipped_runs: dict) -> None:
    d = fig.check_car_trajectory(shipped_runs["car_run"]["dir"])
    (legend,) = d["legends"]  # under the plot: the failing steps named there, not over the lines
    assert [entry.rsplit(", ", 1)[-1] for entry in legend[3:]] == [
        "infeasible at step 91", "infeasible at step 142"
    ]  # fmt: skip


LF_FIGURES = {
    "lf_run": ("leader_follower.png", "follow.gif", "constant (H=0)", "adaptive (H=4)"),
    "lf_bounded": ("leader_follower.png", "follow.gif", "constant (H=0)", "adaptive (H=3)"),
    "lf_compare": ("compare_panels.png", "compare_follow.gif", None, None),
}


def lf_runs(run_dir: Path, name: str) -> tuple[list, list]:
    """(panel runs, animated runs) as (label, trajectory csv)."""
    _, _, first, second = LF_FIGURES[name]
    if first is None:  # a compare directory: every horizon, the extreme ones animated
        horizons = [(f"H = {h}", run_dir / f"trajectory_H{h}.csv") for h in (0, 2, 4)]
        return horizons, [("constant (H=0)", horizons[0][1]), ("adaptive (H=4)", horizons[2][1])]
    runs = [(first, run_dir / "trajectory_initial.csv"), (second, run_dir / "trajectory.csv")]
    return runs, runs


@pytest.mark.parametrize("name", list(LF_FIGURES))
def test_leader_follower_panels_and_animation_are_the_trajectories(
    shipped_runs: dict, name: str
) -> None:
    run_dir = shipped_runs[name]["dir"]
    png, gif, *_ = LF_FIGURES[name]
    panels, animated = lf_runs(run_dir, name)
    m = fig.metrics(run_dir)
    fig.check_lf_panels(run_dir / png, panels, m)
    fig.check_follow_gif(run_dir / gif, animated, m)


@pytest.mark.parametrize("name", ["car_system_run", "lfs_run", "acc_run", "di_run", "di_adapt"])
def test_generic_figures_are_the_trajectory(shipped_runs: dict, name: str) -> None:
    run_dir = shipped_runs[name]["dir"]
    fig.check_generic_trajectory(run_dir)
    initial = run_dir / "trajectory_initial.csv"
    runs = [("θ", run_dir / "trajectory.csv")]
    if initial.is_file():
        runs = [("initial θ", initial), ("final θ", run_dir / "trajectory.csv")]
    fig.check_generic_barriers(run_dir, runs)


def test_generic_barriers_of_a_compare_directory_are_every_horizon(shipped_runs: dict) -> None:
    """A scenario without figures of its own, compared over horizons: barriers.png alone, one
    colour per horizon (configs/acc.yaml has a reward, so --horizons runs)."""
    run_dir = shipped_runs["acc_compare"]["dir"]
    assert sorted(shipped_runs["acc_compare"]["drawn"]) == ["barriers.png"]
    runs = [(f"H = {h}", run_dir / f"trajectory_H{h}.csv") for h in (0, 2)]
    d = fig.check_generic_barriers(run_dir, runs)
    top = fig.plot_axes(d)[0]
    assert [ln["label"] for ln in top["lines"]][:2] == ["H = 0: headway", "H = 0: speed"]


@pytest.mark.parametrize("name", ["lf_bounded", "acc_run", "di_run", "di_adapt"])
def test_bounds_figure_is_the_bound_rows(shipped_runs: dict, name: str) -> None:
    fig.check_bounds(shipped_runs[name]["dir"])


@pytest.mark.parametrize("name", ["acc_uncertain", "lf_uncertain"])
def test_robustness_figure_is_robustness_csv(shipped_runs: dict, name: str) -> None:
    fig.check_robustness(shipped_runs[name]["dir"])


def test_best_so_far_is_best_so_far_csv(shipped_runs: dict) -> None:
    fig.check_best_so_far(shipped_runs["car_methods"]["dir"])


def drawn_of(shipped_runs: dict, name: str, figure: str) -> dict[str, Any]:
    return shipped_runs[name]["drawn"][figure]


# -- rfggd plot: the redraw is the original ------------------------------------------------------


@pytest.mark.parametrize("name", RUNS)
def test_plot_redraw_equals_what_the_run_drew(
    shipped_runs: dict, name: str, tmp_path: Path
) -> None:
    run = shipped_runs[name]
    run_dir = tmp_path / name
    shutil.copytree(run["dir"], run_dir)
    for figure in run["drawn"]:
        (run_dir / figure).unlink()
    result = CliRunner().invoke(app, ["plot", str(run_dir)])
    assert result.exit_code == 0, result.output
    written = [line.removeprefix("wrote ") for line in result.stdout.splitlines()]
    assert sorted(Path(p).name for p in written) == sorted(run["drawn"])
    for figure, original in run["drawn"].items():
        fig.assert_same_drawing(drawn(run_dir / figure), original, f"{name}/{figure}")
        assert (run_dir / figure).read_bytes() == run["bytes"][figure], (name, figure)


def test_every_planar_shipped_config_draws_its_scene(shipped_runs: dict) -> None:
    """scene.png for the configs with a plane (the double integrators, the leader-follower as
    expressions, with heading arrows), none for the others; its path is the run's positions."""
    planar = {"di_run", "di_adapt", "di_disc_run", "lfs_run"}
    assert {n for n, run in shipped_runs.items() if "scene.png" in run["drawn"]} == planar
    for name in planar:
        run = shipped_runs[name]
        ax = run["drawn"]["scene.png"]["axes"][0]
        x, y = ("x", "y") if name == "lfs_run" else ("px", "py")
        table = np.genfromtxt(run["dir"] / "trajectory.csv", delimiter=",", names=True)
        ok = np.isfinite(table[x]) & np.isfinite(table[y])
        (path,) = [c for c in ax["collections"] if c["type"] == "LineCollection"]
        starts = np.array([s[0] for s in path["segments"]])
        np.testing.assert_allclose(starts, np.column_stack([table[x][ok], table[y][ok]])[:-1])
        assert any(c["type"] == "Quiver" for c in ax["collections"]) == (name == "lfs_run")
        fig.check_scene_gif(run["dir"], (x, y), "psi" if name == "lfs_run" else None)
    assert {n for n, run in shipped_runs.items() if "scene.gif" in run["drawn"]} == planar


# -- every figure reads cleanly (issue 28: the layout defects) ---------------------------------


@pytest.mark.parametrize("name", RUNS)
def test_every_figure_shows_its_data_uncovered(shipped_runs: dict, name: str) -> None:
    """Every point inside its axes (zero on a log axis drawn, markers not cut by the frame), no
    legend over a data point, no line through a label, no two series of an axes alike — on
    every PNG and every GIF frame a shipped config draws (tests/layout.py)."""
    problems = []
    for figure, drawing in shipped_runs[name]["drawn"].items():
        frames = drawing.get("frames") or [drawing]
        for k, frame in enumerate(frames):
            where = figure if len(frames) == 1 else f"{figure} frame {k}"
            problems += [f"{where}: {why}" for why in layout_problems(frame)]
    assert not problems, "\n".join(problems)

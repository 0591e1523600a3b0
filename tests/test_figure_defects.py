"""The figure defects of issue 28, each caught from the figure's drawn data
(:func:`rfggd_cli.plots.drawn`): an empty limiting panel for a feasible run; two rows of one
figure drawn in the same style; a module scenario's title; states of different units on one
axis; and the layout checks of tests/layout.py (a point the axes do not show, zero on a log
axis, a marker cut at the frame, a legend over data, a line through a label), shown to catch
each defect on a figure drawn with it, then run on every shipped figure
(tests/test_figure_data.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.plots import drawn
from rfggd_cli.plots.style import png_figure, symlog_scale
from tests import figures as fig
from tests.layout import layout_problems
from tests.paths import CONFIGS

runner = CliRunner()


def _run(config: Path, out: Path, *sets: str) -> Path:
    res = runner.invoke(app, ["run", str(config), *[a for s in sets for a in ("--set", s)],
                              "--out", str(out), "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out


def test_a_feasible_run_has_no_empty_limiting_panel(tmp_path):
    """Before: bounds.png of the double integrator at θ = 1 (feasible throughout, not adapted)
    drew a third panel, "limiting rows", with nothing in it."""
    out = _run(CONFIGS / "double_integrator.yaml", tmp_path / "run", "adaptation.method=none")
    axes = fig.plot_axes(drawn(out / "bounds.png"))
    assert [ax["ylabel"] for ax in axes] == ["ax (m/s²)", "ay (m/s²)"]
    assert axes[0]["title"].startswith("inputs and bounds")
    fig.check_bounds(out)


def test_no_two_rows_of_the_barriers_figure_share_a_style(tmp_path):
    """Before: with an initial and a final θ, barriers.png gave each run a colour and each row
    one of three line styles, so the fourth row looked like the first."""
    out = _run(CONFIGS / "double_integrator.yaml", tmp_path / "run", "steps=150",
               "controller.params={p1: 10, p2: 3, k: 1}", "adaptation.iterations=1")  # fmt: skip
    for ax in fig.plot_axes(drawn(out / "barriers.png")):
        series = [ln for ln in ax["lines"] if ln["label"] and not ln["label"].startswith("_")
                  and ln["label"] != "first infeasible"]  # fmt: skip
        styles = [(ln["color"], ln["linestyle"], ln["marker"]) for ln in series]
        assert len(series) >= 4 and len(set(styles)) == len(styles), [ln["label"] for ln in series]
    assert np.isfinite(fig.plot_axes(drawn(out / "barriers.png"))[0]["ylim"]).all()


def test_a_module_scenario_is_titled_by_its_module(tmp_path):
    """Before: the figures of `scenario: wall_robot:SCENARIO` were titled "wall_robot:SCENARIO"."""
    from tests.test_docs import blocks

    (tmp_path / "wall_robot.py").write_text(blocks("scenarios.md", "python")[0])
    (reference,) = [b for b in blocks("scenarios.md", "yaml") if "wall_robot:SCENARIO" in b]
    (tmp_path / "wall.yaml").write_text(reference)
    out = _run(tmp_path / "wall.yaml", tmp_path / "run")
    for name in ("trajectory.png", "barriers.png"):
        titles = [ax["title"] for ax in fig.plot_axes(drawn(out / name)) if ax["title"]]
        assert titles == ["wall_robot"], (name, titles)


def _drawn_with(tmp_path: Path, draw) -> list[str]:
    """The layout problems of a figure ``draw(ax)`` draws (written through png_figure)."""
    out = tmp_path / "figure.png"
    with png_figure(out) as (_, ax):
        draw(ax)
    return layout_problems(drawn(out))


def _log_with_zero(ax, symlog=False):
    ax.plot([0.3, 0.2, 0.25], [0.07, 0.0, 0.0], "o", label="iterate")
    ax.plot([0.01, 10.0], [0.01, 10.0], "x", label="candidate")
    ax.set_xscale("log")
    if symlog:  # the fix: 0 drawn below the decades, the frame around every marker
        symlog_scale(ax, "y", 0.01)
        ax.set_ylim(-0.005, 30.0)
        ax.set_xlim(0.005, 30.0)
    else:
        ax.set_yscale("log")


def _star_at_edge(ax, pad=False):
    ax.plot([10.0, 100.0], [10.0, 40.0], "*", markersize=13, label="end")
    ax.set_xlim(0.05, 100.0 if not pad else 120.0)


def _legend_over_data(ax, outside=False):
    ax.plot(np.linspace(0, 1, 50), np.linspace(1, 0.9, 50), label="series")
    if outside:
        fig_legend = ax.figure.legend(loc="outside lower center")
        assert fig_legend
    else:
        ax.legend(loc="upper left")


def _label_on_line(ax, clear=False):
    ax.plot([0.0, 1.0], [0.0, 1.0], label="rear")
    ax.annotate("infeasible at step 142", (0.9, 0.1 if clear else 0.9), ha="center")


def _alike(ax, distinct=False):
    ax.plot([0, 1], [0, 1], color="C0", linestyle="-", label="h1")
    ax.plot([0, 1], [1, 0], color="C0", linestyle="--" if distinct else "-", label="h4")


def _failure_like_a_row(ax, distinct=False):
    ax.plot([0, 1], [0, 1], color="C0", linestyle=":", label="initial θ: goal")
    ax.axvline(0.5, color="C0", linestyle="-." if distinct else ":", label="first infeasible")


@pytest.mark.parametrize(
    ("draw", "fixed", "expected"),
    [
        (_log_with_zero, lambda ax: _log_with_zero(ax, symlog=True),
         "'iterate' has 2 point(s) not fully shown, first at (0.2, 0)"),
        (_star_at_edge, lambda ax: _star_at_edge(ax, pad=True),
         "'end' has 1 point(s) not fully shown, first at (100, 40)"),
        (_legend_over_data, lambda ax: _legend_over_data(ax, outside=True),
         "the legend covers"),
        (_label_on_line, lambda ax: _label_on_line(ax, clear=True),
         "'rear' runs through the label 'infeasible at step 142'"),
        (_alike, lambda ax: _alike(ax, distinct=True), "'h4' is drawn like 'h1'"),
        (_failure_like_a_row, lambda ax: _failure_like_a_row(ax, distinct=True),
         "'first infeasible' is drawn like 'initial θ: goal'"),
    ],
)  # fmt: skip
def test_the_layout_checks_catch_each_defect_and_pass_its_fix(tmp_path, draw, fixed, expected):
    problems = _drawn_with(tmp_path, draw)
    assert any(expected in p for p in problems), problems
    assert _drawn_with(tmp_path, fixed) == []


def test_states_of_different_units_get_axes_of_their_own(tmp_path):
    """Before: the ACC's trajectory.png drew v (m/s) and z (m) on one axis labelled "state"."""
    out = _run(CONFIGS / "acc.yaml", tmp_path / "run", "steps=100", "adaptation.method=none")
    axes = fig.plot_axes(drawn(out / "trajectory.png"))
    assert [ax["ylabel"] for ax in axes] == ["v (m/s)", "z (m)", "u (N), bounds dashed"]
    assert [[ln["label"] for ln in ax["lines"]][:1] for ax in axes] == [["v"], ["z"], ["u"]]
    assert fig.plot_axes(drawn(out / "bounds.png"))[0]["ylabel"] == "u (N)"
    fig.check_generic_trajectory(out)


@pytest.mark.parametrize(
    ("sets", "line"),
    [
        (["system.units={v: m/s, w: m}"],
         "error: system.units.w: 'w' is not a state or an input (they are: v, z, u)"),
        (["system.units={v: '$\\frac{m$'}"],
         "error: system.units.v: is not valid matplotlib mathtext"),
    ],
)  # fmt: skip
def test_bad_units_exit_2_with_one_line(sets, line):
    res = runner.invoke(app, ["validate", str(CONFIGS / "acc.yaml"),
                              *[a for s in sets for a in ("--set", s)]])  # fmt: skip
    assert res.exit_code == 2, res.output
    (printed,) = res.output.splitlines()
    assert printed.startswith(line), printed

"""The figure defects of issue 28, each caught from the figure's drawn data
(:func:`rfggd_cli.plots.drawn`): an empty limiting panel for a feasible run; two rows of one
figure drawn in the same style; a module scenario's title. (The others the issue lists are
not fixed yet.)"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.plots import drawn
from tests import figures as fig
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
    assert [ax["ylabel"] for ax in axes] == ["ax", "ay"]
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

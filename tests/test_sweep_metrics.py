"""``sweep.metrics``: which per-cell metrics a sweep records and draws as heatmap panels.

``time_to_unsafety`` is recorded only when listed (the first step whose state has a barrier
below zero; steps + 1 when none), checked against hand-derived cells of the car and against the
rollout's own safety marking; the panels of heatmap.png are checked in tests/figures.py
(``check_heatmap``), here the choice of the default and the refusals."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.artifacts import read_csv
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config
from rfggd_cli.grid import first_unsafe
from rfggd_cli.plots import drawn
from rfggd_cli.plots.heatmap import panel_metrics
from rfggd_cli.scenarios import build_scenario
from tests import figures as fig
from tests.paths import CONFIGS

runner = CliRunner()


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_time_to_unsafety_of_the_car_is_derived_by_hand(tmp_path: Path) -> None:
    """The car's barriers are x − t (the rear vehicle) and 1 + c t − x (the front one): from
    x₀ = 1.05 the front barrier is −0.05 < 0 at step 0; from x₀ = 0.5 both stay positive while
    the QP is feasible (α Δt ≤ 1), so the cell is safe throughout: steps + 1 = 151."""
    out = tmp_path / "sweep"
    res = runner.invoke(app, [
        "sweep", str(CONFIGS / "car.yaml"), "--out", str(out), "-q",
        "--set", "sweep.axes={car.x0: {values: [0.5, 1.05]}, a: {values: [1.0, 3.0]}}",
        "--set", "sweep.metrics=[time_to_infeasibility, time_to_unsafety]",
    ])  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = _rows(out / "heatmap.csv")
    assert list(rows[0]) == ["car.x0", "a", "time_to_infeasibility", "feasible",
                             "time_to_unsafety", "status"]  # fmt: skip
    unsafe = {(r["car.x0"], r["a"]): int(r["time_to_unsafety"]) for r in rows}
    assert unsafe == {("0.5", "1.0"): 151, ("0.5", "3.0"): 151, ("1.05", "1.0"): 0,
                      ("1.05", "3.0"): 0}  # fmt: skip
    axes = fig.plot_axes(drawn(out / "heatmap.png"))
    assert [ax["title"].split(" (")[0] for ax in axes] == [
        "time to infeasibility", "time to unsafety"
    ]  # fmt: skip
    fig.check_heatmap(out, ("car.x0 (m)", "a (1/s)"))


def test_first_unsafe_agrees_with_the_rollouts_safety_marking() -> None:
    """The online cells' time to unsafety (from the recorded states) against the batched
    rollout's marking (at each step, inside the loop), on double-integrator cells of which
    some start inside the obstacle."""
    config = load_config(CONFIGS / "double_integrator.yaml", ["steps=120"])
    scenario = build_scenario(config)
    thetas = np.array([[1.0, 1.0, 1.0], [8.0, 3.0, 1.0], [1.0, 1.0, 1.0], [20.0, 20.0, 1.0]])
    x0 = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [4.0, 0.3, 0.0, 0.0],
                   [3.2, 0.3, 0.0, 0.0]])  # fmt: skip
    marked = rollout(scenario, thetas, 120, x0=x0, record=False, safety=True)
    recorded = rollout(scenario, thetas, 120, x0=x0, record=True)
    found = [first_unsafe(scenario, recorded, b) for b in range(4)]
    assert found == marked.time_to_unsafe.tolist()
    assert found[2] == 0 and found[0] == 121  # inside the obstacle at once; safe throughout


def test_the_default_panels_are_the_informative_metrics(tmp_path: Path) -> None:
    path = tmp_path / "heatmap.csv"
    path.write_text("a,b,time_to_infeasibility,feasible,reward_sum,status\n"
                    "1,1,30,true,-2.0,ok\n1,2,30,true,-1.5,ok\n2,1,30,true,-1.0,ok\n"
                    "2,2,30,true,-0.5,ok\n")  # fmt: skip
    assert panel_metrics(read_csv(path)) == [
        "reward_sum"
    ]  # T flat: the reward shows the difference
    path.write_text(path.read_text().replace("2,2,30", "2,2,12"))
    assert panel_metrics(read_csv(path)) == ["time_to_infeasibility", "reward_sum"]
    assert panel_metrics(read_csv(path), ["reward_sum"]) == ["reward_sum"]
    path.write_text(path.read_text().replace("-", "").replace("1.5", "2.0").replace(
        "1.0", "2.0").replace("0.5", "2.0").replace("2,2,12", "2,2,30"))  # fmt: skip
    assert panel_metrics(read_csv(path)) == ["time_to_infeasibility"]  # nothing varies: T alone


@pytest.mark.parametrize(
    ("sets", "line"),
    [
        (["sweep.metrics=[reward_sum]"],
         "error: sweep.metrics: reward_sum needs a reward, and scenario car has none"),
        (["sweep.metrics=[time_to_safety]"],
         "error: sweep.metrics.0: expected 'time_to_infeasibility', 'reward_sum' or "
         "'time_to_unsafety', got string 'time_to_safety'"),
        (["sweep.metrics=[reward_sum, reward_sum]"],
         "error: sweep.metrics: lists reward_sum more than once"),
        (["scenario=system", "system={states: [x], inputs: [u], x0: [1.0], f: ['0'], "
          "g: [['1']], clfs: [{name: home, V: 'x**2', rate: k}]}", "controller.params={k: 1}",
          "sweep.axes={k: {values: [1, 2]}}", "sweep.metrics=[time_to_unsafety]", "car=null"],
         "error: sweep.metrics: time_to_unsafety needs a barrier (h < 0 is unsafe), and the "
         "scenario system has none"),
    ],
)  # fmt: skip
def test_bad_metrics_exit_2_with_one_line(tmp_path: Path, sets: list[str], line: str) -> None:
    args = ["sweep", str(CONFIGS / "car.yaml"), "--out", str(tmp_path / "s"), "-q"]
    res = runner.invoke(app, [*args, *[a for s in sets for a in ("--set", s)]])
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [line]
    assert not (tmp_path / "s" / "heatmap.csv").exists()


def test_a_reward_panel_spans_the_rewards_even_from_zero(tmp_path: Path) -> None:
    """The colour scale of a reward is its range: from 0 to 0.5 here (a floor of 1 is for
    counts of steps)."""
    from rfggd_cli.plots.heatmap import plot_heatmap

    path = tmp_path / "heatmap.csv"
    path.write_text("a,b,time_to_infeasibility,feasible,reward_sum,status\n"
                    "1,1,30,true,0.0,ok\n1,2,30,true,0.25,ok\n2,1,30,true,0.5,ok\n"
                    "2,2,30,true,0.1,ok\n")  # fmt: skip
    out = plot_heatmap(path, tmp_path / "h.png", max_steps=30, metrics=["reward_sum"])
    (ax,) = fig.plot_axes(drawn(out))
    (mesh,) = fig.of_type(ax, "QuadMesh")
    assert mesh["clim"] == (0.0, 0.5) and mesh["cmap"] == "magma"

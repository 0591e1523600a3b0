"""Input bounds in every scenario, adaptation modes, every variant with bounds, online Case 2
with several updates per step, and runs that cannot be made feasible say so plainly."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.adapt.rfggd import RFGGD
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config, parse_config
from rfggd_cli.experiment import run_experiment
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.scenarios.car import car_scenario
from tests.paths import CONFIGS

BOUNDS_4 = "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}"
runner = CliRunner()


@pytest.mark.parametrize(
    ("config", "bounds", "rows"),
    [
        ("car.yaml", "{u: [-0.5, 0.5]}", ("u_max", "u_min")),
        ("leader_follower.yaml", "{v: [-4, 4], omega: [-.inf, 2]}",
         ("v_max", "v_min", "omega_max")),
        ("acc.yaml", "{u: [-1000, .inf]}", ("u_min",)),
        ("double_integrator.yaml", "{ax: [-2, 2]}", ("ax_max", "ax_min")),
        ("car_system.yaml", "{u: ['-0.5 - t', 0.5]}", ("u_max", "u_min")),
    ],
)  # fmt: skip
def test_input_bounds_are_one_key_for_every_scenario(config, bounds, rows):
    cfg = load_config(CONFIGS / config, [f"controller.input_bounds={bounds}"])
    names = build_scenario(cfg).controller.row_names
    assert tuple(n for n in names if n.endswith(("_max", "_min"))) == rows


def test_expressions_in_bounds_are_for_expression_systems_only():
    res = runner.invoke(app, ["validate", str(CONFIGS / "car.yaml"), "--set",
                              "controller.input_bounds={u: ['-t', 1]}"])  # fmt: skip
    assert res.exit_code == 2
    assert "controller.input_bounds.u: expected numbers or ±.inf" in res.output


def test_the_old_leader_follower_key_says_where_the_bounds_moved():
    res = runner.invoke(app, ["validate", str(CONFIGS / "leader_follower.yaml"), "--set",
                              "leader_follower.input_bounds={v: [-4, 4]}"])  # fmt: skip
    assert res.exit_code == 2
    (line,) = [x for x in res.output.splitlines() if x.strip()]
    assert line.startswith(
        "error: leader_follower.input_bounds: moved to `controller.input_bounds`"
    )


def test_modes_have_a_documented_default_per_scenario_and_validate_shows_it():
    car = parse_config({"scenario": "car", "dt": 0.01, "steps": 10})
    lf = parse_config({"scenario": "leader_follower", "dt": 0.01, "steps": 10})
    assert (car.adaptation.mode, lf.adaptation.mode) == ("offline", "online")
    res = runner.invoke(app, ["validate", str(CONFIGS / "acc.yaml")])
    assert "  mode: offline\n" in res.output
    help_text = runner.invoke(app, ["run", "--help"]).output
    assert "offline" in help_text and "online" in help_text


def test_online_with_horizon_zero_keeps_theta_constant_in_rfggd_run():
    cfg = load_config(CONFIGS / "leader_follower.yaml", ["steps=120", "adaptation.horizon=0"])
    res = run_experiment(cfg)
    assert (res.theta_path == cfg.controller.params["k"]).any()
    assert np.all(res.theta_path == res.theta_path[0])
    sc = build_scenario(cfg)
    np.testing.assert_array_equal(res.roll.x[:, 0], rollout(sc, sc.theta0, 120).x[:, 0])


def test_offline_mode_iterates_on_the_whole_horizon_and_ignores_the_look_ahead():
    overrides = ["steps=120", "adaptation.mode=offline", "adaptation.iterations=2"]
    a = run_experiment(load_config(CONFIGS / "leader_follower.yaml", overrides))
    b = run_experiment(load_config(CONFIGS / "leader_follower.yaml",
                                   [*overrides, "adaptation.horizon=7"]))  # fmt: skip
    assert a.adaptation is not None and a.theta_path is None
    assert a.metrics["params_final"] == b.metrics["params_final"]


@pytest.mark.parametrize("variant", ["verified", "paper", "unconstrained"])
def test_every_variant_runs_with_bounds_and_never_beats_the_closed_form(variant):
    """|u| ≤ 0.5: the car loses ground on the rear vehicle at 0.5 m/s, h₁ = 0.5 − 0.005k, and
    step k is feasible iff a h₁ ≥ 1 − 0.5, i.e. k ≤ 99 at a = 100: at most 100 feasible steps."""
    sc = car_scenario(input_bounds={"u": (-0.5, 0.5)})
    res = RFGGD(sc, 150, AdaptSettings(variant=variant, iterations=20)).run(np.array([3.0, 1.0]))
    assert res.initial_time_to_infeasibility == 67
    assert 67 <= res.final_time_to_infeasibility <= 100
    if variant == "verified":
        assert res.final_time_to_infeasibility == 100


def test_online_case2_takes_several_updates_where_one_per_step_fails():
    base = [BOUNDS_4, "steps=150", "adaptation.starts=0"]  # local updates only
    lf = CONFIGS / "leader_follower.yaml"
    one_config = load_config(lf, [*base, "adaptation.max_updates_per_step=1"])
    one = run_experiment(one_config, companion=False)
    many = run_experiment(load_config(lf, base), companion=False)
    assert one.metrics["time_to_infeasibility"] < 20
    assert many.metrics["time_to_infeasibility"] == 150
    assert many.metrics["accepted_updates"] > 100


def test_online_global_look_gets_out_where_local_updates_stay_infeasible():
    """Start (0, 0.6, 0.3) with |v|, |ω| ≤ 4: local online updates fail at step 14; with the
    shipped 64 starts the look-ahead jumps to a better θ and the run stays feasible."""
    base = [BOUNDS_4, "steps=200", "leader_follower.follower_start=[0.0, 0.6, 0.3]"]
    lf = CONFIGS / "leader_follower.yaml"
    local = run_experiment(load_config(lf, [*base, "adaptation.starts=0"]), companion=False)
    both = run_experiment(load_config(lf, base), companion=False)
    assert local.metrics["time_to_infeasibility"] < 20
    assert both.metrics["time_to_infeasibility"] == 200


def test_a_run_that_cannot_be_made_feasible_says_so_plainly(tmp_path: Path):
    """|u| ≤ 0.5 and 150 steps: nothing is feasible throughout (the closed form stops at 100);
    the run ends normally and reports the best horizon, why it stopped and what limited it."""
    out = tmp_path / "run"
    bounds = "controller.input_bounds={u: [-0.5, 0.5]}"
    res = runner.invoke(app, ["run", str(CONFIGS / "car.yaml"), "--set", bounds, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "not feasible: no θ found that keeps all 150 steps feasible; the best reaches 100" in (
        res.output
    )
    assert "limited by cbf_h1, u_max" in res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["feasible"] is False and metrics["final_time_to_infeasibility"] == 100
    assert metrics["limiting"] == ["cbf_h1", "u_max"]
    assert (out / "bounds.png").is_file()

"""Leader-follower: constant parameters, online receding-horizon adaptation, the compare command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image
from typer.testing import CliRunner

from rfggd_cli.adapt import AdaptSettings
from rfggd_cli.artifacts import read_csv
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.online import run_online
from rfggd_cli.scenarios.leader_follower import leader_follower_scenario

LF = Path(__file__).resolve().parents[1] / "configs" / "leader_follower.yaml"
SETTINGS = AdaptSettings(trust_radius=0.05, trust_radius_max=1.0)


def test_constant_parameters_feasible_for_1000_steps():
    sc = leader_follower_scenario()
    roll = rollout(sc, sc.theta0, 1000)
    assert roll.time_to_infeasibility[0] == 1000
    hs = np.array([b.value(roll.t[:-1], roll.x[:-1, 0]) for b in sc.controller.barriers])
    assert hs.min() > 0  # the leader stays in range and in view
    # the leader moves as specified: x_L = 1 + t, Euler-stepped y velocity 12 sin(4πt)
    np.testing.assert_allclose(roll.x[-1, 0, 3], 1.0 + 10.0, atol=1e-9)
    vy = 12 * np.sin(4 * np.pi * roll.t[:-1])
    np.testing.assert_allclose(np.diff(roll.x[:, 0, 4]), 0.01 * vy, atol=1e-12)


def test_horizon_zero_leaves_parameters_unchanged():
    sc = leader_follower_scenario()
    res = run_online(sc, 50, 0, SETTINGS)
    assert (res.theta_path == sc.theta0).all() and res.accepted == 0
    ref = rollout(sc, sc.theta0, 50)
    np.testing.assert_array_equal(res.roll.x[:, 0], ref.x[:, 0])


def test_short_adaptive_run_raises_reward_and_stays_feasible():
    sc = leader_follower_scenario()
    steps = 150
    const = rollout(sc, sc.theta0, steps)
    res = run_online(sc, steps, 5, SETTINGS)
    assert res.roll.time_to_infeasibility[0] == steps
    assert res.accepted > 10
    assert np.nanmean(res.roll.rewards[:, 0]) > np.nanmean(const.rewards[:, 0]) + 0.01
    assert (res.theta_path >= 0).all() and (res.theta_path <= 100).all()
    # parameters change only by accepted steps within the trust radius
    steps_taken = np.abs(np.diff(res.theta_path, axis=0)).max(axis=1)
    assert steps_taken.max() <= SETTINGS.trust_radius_max + 1e-12


def test_compare_command_writes_table_trajectories_figures_and_gif(tmp_path):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(
        app,
        [
            "compare",
            str(LF),
            "--horizons",
            "0,5",
            "--set",
            "steps=80",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert res.exit_code == 0, res.output
    table = read_csv(out / "horizons.csv")
    assert table["horizon"] == ["0", "5"]
    assert table["feasible_steps"] == ["80", "80"]
    assert float(table["reward_mean"][1]) > float(table["reward_mean"][0])
    traj = read_csv(out / "trajectory_H5.csv")
    for col in (
        "t",
        "x",
        "y",
        "psi",
        "leader_x",
        "leader_y",
        "v",
        "omega",
        "h1",
        "h2",
        "h3",
        "V",
        "reward",
        "k",
        "alpha1",
        "alpha2",
        "alpha3",
        "feasible",
    ):
        assert col in traj, col
    assert len(set(traj["alpha1"])) > 1  # the parameters adapt along the run
    assert len(set(read_csv(out / "trajectory_H0.csv")["alpha1"])) == 1
    gif = next(out.glob("*.gif"))
    with Image.open(gif) as im:
        assert im.n_frames > 1
    assert next(out.glob("*panels*.png")).stat().st_size > 1000
    m = json.loads((out / "metrics.json").read_text())
    assert m["horizons"] == [0, 5]

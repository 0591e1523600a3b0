"""``rfggd run configs/leader_follower.yaml``: the run directory file by file, and its redraw.

An online run (H = 4, 40 steps) writes config.yaml, trajectory.csv (the adaptive closed loop),
trajectory_initial.csv (the same config with constant θ₀, for the comparison),
leader_follower.png, follow.gif and metrics.json (with the constant run's ``constant_*``
metrics). Each file is checked against an independent computation or the others: the library's
online run, a ``method: none`` run of the same config, the CSV columns, the GIF frames.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.config import dump_config_yaml, load_config
from rfggd_cli.online import run_online
from rfggd_cli.rundir import is_complete
from rfggd_cli.scenarios import build_scenario
from tests import figures as fig

LF = fig.CONFIGS / "leader_follower.yaml"
STEPS, H = 40, 4
OVERRIDES = [f"steps={STEPS}", f"adaptation.horizon={H}"]
LABELS = ("constant (H=0)", f"adaptive (H={H})")
FILES = [
    "config.yaml",
    "trajectory.csv",
    "trajectory_initial.csv",
    "leader_follower.png",
    "follow.gif",
    "metrics.json",
]  # fmt: skip, in the order they are written
FIGURES = ("leader_follower.png", "follow.gif")


def invoke(*args: Any) -> Any:
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def lf_dir(shipped_runs: dict) -> dict[str, Any]:
    """``rfggd run configs/leader_follower.yaml --set steps=40 --set adaptation.horizon=4``,
    run once for the session (tests.figures.RUNS["lf_run"])."""
    command, config, options = fig.RUNS["lf_run"]
    assert (command, config) == ("run", "leader_follower.yaml")
    assert list(options) == [part for o in OVERRIDES for part in ("--set", o)]
    return shipped_runs["lf_run"]


def test_the_directory_holds_exactly_its_artifacts(lf_dir: dict) -> None:
    out = lf_dir["dir"]
    assert sorted(p.name for p in out.iterdir()) == sorted([".rfggd-artifacts", *FILES])
    assert (out / ".rfggd-artifacts").read_text().splitlines() == FILES
    assert is_complete(out)


def test_config_yaml_is_the_resolved_config(lf_dir: dict) -> None:
    written = load_config(lf_dir["dir"] / "config.yaml")
    assert written == load_config(LF, OVERRIDES)
    assert (lf_dir["dir"] / "config.yaml").read_text() == dump_config_yaml(written)
    assert (written.steps, written.adaptation.horizon, written.adaptation.mode) == (
        STEPS,
        H,
        "online",
    )


def test_trajectory_initial_is_the_same_config_with_constant_parameters(
    lf_dir: dict, tmp_path: Path
) -> None:
    out = lf_dir["dir"]
    constant = tmp_path / "constant"
    sets = [part for o in [*OVERRIDES, "adaptation.method=none"] for part in ("--set", o)]
    assert invoke("run", LF, *sets, "--out", constant, "-q").exit_code == 0
    assert (out / "trajectory_initial.csv").read_bytes() == (
        constant / "trajectory.csv"
    ).read_bytes()
    tab = fig.table(out / "trajectory_initial.csv")
    params = fig.metrics(out)["params_initial"]
    for name, value in params.items():
        assert set(fig.num(tab, name)) == {value}  # θ₀ throughout
    assert params == load_config(LF).controller.params


def test_trajectory_is_the_online_adaptation(lf_dir: dict) -> None:
    """The CSV is the library's online run of the same config, to the bit."""
    config = load_config(LF, OVERRIDES)
    scenario = build_scenario(config)
    online = run_online(scenario, STEPS, H, config.adapt_settings())
    tab = fig.table(lf_dir["dir"] / "trajectory.csv")
    T = int(online.roll.time_to_infeasibility[0])
    rows = min(T + 1, STEPS)
    assert len(tab["step"]) == rows
    for i, name in enumerate(scenario.dynamics.state_names):
        np.testing.assert_array_equal(fig.num(tab, name), online.roll.x[:rows, 0, i])
    for j, name in enumerate(scenario.param_names):
        np.testing.assert_array_equal(fig.num(tab, name), online.theta_path[:rows, j])
    assert [int(v) for v in tab["lookahead_steps"]] == [t for t, _ in online.lookahead[:rows]]
    assert len({tuple(r) for r in online.theta_path[:rows]}) > 1  # θ adapts along the run


def test_metrics_are_the_two_trajectories(lf_dir: dict) -> None:
    out = lf_dir["dir"]
    m = fig.metrics(out)
    adaptive = fig.table(out / "trajectory.csv")
    constant = fig.table(out / "trajectory_initial.csv")

    def feasible_steps(tab: dict) -> int:
        feasible = fig.flag(tab, "feasible")
        return int(feasible.size if feasible.all() else np.flatnonzero(~feasible)[0])

    T, T0 = feasible_steps(adaptive), feasible_steps(constant)
    assert m["time_to_infeasibility"] == T and m["constant_time_to_infeasibility"] == T0
    assert m["feasible"] == (T == STEPS) and m["max_steps"] == STEPS
    reward, reward0 = fig.num(adaptive, "reward")[:T], fig.num(constant, "reward")[:T0]
    assert m["reward_sum"] == pytest.approx(math.fsum(reward), rel=1e-12)
    assert m["reward_mean"] == pytest.approx(math.fsum(reward) / T, rel=1e-12)
    assert m["constant_reward_mean"] == pytest.approx(math.fsum(reward0) / T0, rel=1e-12)
    assert m["reward_mean"] > m["constant_reward_mean"]  # adaptation earns reward
    names = m["param_names"]
    theta = np.column_stack([fig.num(adaptive, n) for n in names])
    assert m["params"] == dict(zip(names, theta[0].tolist(), strict=True))
    assert m["params_final"] == dict(zip(names, theta[T - 1].tolist(), strict=True))
    assert m["params_initial"] == {n: fig.num(constant, n)[0] for n in names}
    changes = int(np.any(np.diff(theta[:T], axis=0) != 0, axis=1).sum())
    assert 0 < changes <= m["accepted_updates"]  # θ moves only by accepted updates
    assert (m["adaptation"], m["horizon"], m["scenario"]) == ("rfggd-online", H, "leader_follower")
    assert m["info"] == {"fov_deg": 60.0, "s_min": 0.3, "s_max": 3.0, "s_d": 1.65}
    assert json.loads((out / "metrics.json").read_text())["status"] == "complete"


def test_the_summary_prints_the_metrics(lf_dir: dict) -> None:
    m = fig.metrics(lf_dir["dir"])
    params = ", ".join(f"{k} = {v:.4g}" for k, v in m["params_initial"].items())
    final = ", ".join(f"{k} = {v:.4g}" for k, v in m["params_final"].items())
    lines = lf_dir["stdout"].splitlines()
    assert lines[-5:-2] == [
        f"online RFGGD, H = {H}: feasible for {m['time_to_infeasibility']} of {STEPS} steps "
        f"(constant θ: {m['constant_time_to_infeasibility']}); {m['accepted_updates']} "
        "accepted updates",
        f"params: {params} -> {final}",
        f"reward mean: {m['reward_mean']:.4g} (constant θ: {m['constant_reward_mean']:.4g})",
    ]
    assert lines[-2] == f"wall time: {m['wall_seconds']:.3f} s"
    assert lines[-1] == f"run directory: {lf_dir['dir']}"


def test_panels_and_animation_show_the_constant_and_the_adaptive_run(lf_dir: dict) -> None:
    out = lf_dir["dir"]
    runs = [(LABELS[0], out / "trajectory_initial.csv"), (LABELS[1], out / "trajectory.csv")]
    m = fig.metrics(out)
    fig.check_lf_panels(out / "leader_follower.png", runs, m)
    d = fig.check_follow_gif(out / "follow.gif", runs, m, pixels=5)
    assert len(d["frames"]) == STEPS  # fewer rows than the 60 frames asked for
    fig.assert_image_size(out / "follow.gif", d)
    # the follower moves: its position differs between the first and the last frame
    first, last = d["frames"][0]["axes"][1]["lines"][2], d["frames"][-1]["axes"][1]["lines"][2]
    assert (first["x"][0], first["y"][0]) != (last["x"][0], last["y"][0])


def copy_without(lf_dir: dict, tmp_path: Path, *names: str) -> Path:
    run_dir = tmp_path / "copy"
    shutil.copytree(lf_dir["dir"], run_dir)
    for name in names:
        (run_dir / name).unlink()
    return run_dir


def plotted(run_dir: Path) -> list[str]:
    result = invoke("plot", run_dir)
    assert result.exit_code == 0, result.output
    return [Path(line.removeprefix("wrote ")).name for line in result.stdout.splitlines()]


def test_redraw_of_the_run_equals_the_run(lf_dir: dict) -> None:
    """Drawn by tests/test_figure_data.py::test_plot_redraw_equals_what_the_run_drew[lf_run];
    here: the run drew exactly its two figures."""
    assert sorted(lf_dir["drawn"]) == sorted(FIGURES)


def test_redraw_without_the_constant_run_draws_the_adaptive_run_alone(
    lf_dir: dict, tmp_path: Path
) -> None:
    run_dir = copy_without(lf_dir, tmp_path, *FIGURES, "trajectory_initial.csv")
    assert plotted(run_dir) == ["leader_follower.png"]  # no animation without a comparison
    assert not (run_dir / "follow.gif").exists()
    runs = [(LABELS[1], run_dir / "trajectory.csv")]
    fig.check_lf_panels(run_dir / "leader_follower.png", runs, fig.metrics(run_dir))


def test_redraw_without_metrics_reads_the_scenario_from_config_yaml(
    lf_dir: dict, tmp_path: Path
) -> None:
    run_dir = copy_without(lf_dir, tmp_path, *FIGURES, "metrics.json")
    assert plotted(run_dir) == list(FIGURES)
    runs = [(LABELS[0], run_dir / "trajectory_initial.csv"), ("θ", run_dir / "trajectory.csv")]
    defaults = {"info": {"fov_deg": 60.0, "s_min": 0.3, "s_max": 3.0}}  # the scenario's
    fig.check_lf_panels(run_dir / "leader_follower.png", runs, defaults)
    fig.check_follow_gif(run_dir / "follow.gif", runs, defaults, pixels=1)

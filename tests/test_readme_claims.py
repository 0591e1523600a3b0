"""README claims, each against what the code does.

* ``rfggd compare --horizons`` refuses a scenario without a reward (online adaptation improves
  one) with one line, exit 2; ``compare --methods`` works without one.
* Online H = 1 equals H = 0 (the first look-ahead reward depends on the current state only, so
  its gradient is zero): the README's H = 0 and H = 1 rows, to their digits.
* The online trust radius never drops below ``adaptation.trust_radius_min``, and reaches it.
* "``rfggd run DIR/config.yaml`` repeats it": the repeated run's artifacts equal the run's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import rfggd_cli.adapt.rfggd as rfggd_module
import rfggd_cli.online as online_module
from rfggd_cli.cli import app
from rfggd_cli.compare import run_compare
from rfggd_cli.config import load_config
from rfggd_cli.online import run_online
from rfggd_cli.plots import drawn
from rfggd_cli.rundir import is_complete
from rfggd_cli.scenarios import build_scenario
from tests import figures as fig
from tests.paths import ROOT

CONFIGS = ROOT / "configs"
LF = CONFIGS / "leader_follower.yaml"


def invoke(*args: Any) -> Any:
    return CliRunner().invoke(app, [str(a) for a in args])


# -- compare needs a reward for --horizons, not for --methods ---------------------------------


@pytest.mark.parametrize("config", ["car.yaml", "car_system.yaml"])
def test_compare_horizons_refuses_a_scenario_without_a_reward(config: str, tmp_path) -> None:
    out = tmp_path / "c"
    result = invoke("compare", CONFIGS / config, "--horizons", "0,5", "--out", out)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    (line,) = result.stderr.splitlines()
    scenario = "car" if config == "car.yaml" else "system"
    assert line == (
        f"error: scenario: --horizons runs online adaptation, which improves a reward; scenario "
        f"{scenario} has none (compare --methods works without one, or sweep adaptation.horizon)"
    )
    assert not is_complete(out)
    assert not [p for p in out.iterdir() if not p.name.startswith(".")]  # nothing written


def test_compare_methods_works_without_a_reward(shipped_runs: dict) -> None:
    """``rfggd compare configs/car.yaml --methods constant,random,rfggd`` (tests.figures.RUNS)."""
    run_dir = shipped_runs["car_methods"]["dir"]
    rows = fig.table(run_dir / "compare.csv")
    assert rows["method"] == ["constant", "random", "random", "random", "rfggd"]
    assert rows["seed"] == ["0", "0", "1", "2", "0"]
    assert set(rows["reward_sum"]) == {""}  # no reward: no reward sums
    tti = dict(zip(rows["method"], rows["time_to_infeasibility"], strict=False))
    assert tti["constant"] == "91"  # θ₀ = (3, 1)
    assert int(tti["rfggd"]) > 91
    assert fig.metrics(run_dir)["methods"] == ["constant", "random", "rfggd"]


# -- online H = 1 is H = 0 --------------------------------------------------------------------


def readme_horizon_rows() -> dict[int, list[str]]:
    """The README's leader-follower table: {H: [feasible steps, reward mean, reward sum]}."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    first = lines.index("| H | feasible steps | reward mean | reward sum | wall s |")
    rows = {}
    for line in lines[first + 2 :]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        rows[int(cells[0])] = cells[1:4]
    return rows


def test_online_h1_equals_h0_as_the_readme_table_says() -> None:
    config = load_config(LF)  # the shipped 1000 steps
    result = run_compare(config, horizons=[0, 1])
    assert result.tables[0] == result.tables[1]  # every column of every step, θ included
    h0, h1 = result.rows
    for row in (h0, h1):
        row.pop("wall_seconds"), row.pop("horizon")
    assert h0 == h1
    readme = readme_horizon_rows()
    assert readme[0] == readme[1]
    steps, mean, total = readme[0]
    assert (str(h0["feasible_steps"]), f"{h0['reward_mean']:.4f}", f"{h0['reward_sum']:.1f}") == (
        steps,
        mean,
        total,
    )


def test_h1_lookahead_reward_has_no_gradient() -> None:
    """Why H = 1 is H = 0: no update is ever proposed, though every step is differentiated."""
    config = load_config(LF, ["steps=60"])
    scenario = build_scenario(config)
    run = run_online(scenario, 60, 1, config.adapt_settings())
    assert (run.accepted, run.rejected) == (0, 0)
    assert run.sensitivity_passes == 60  # each step's look-ahead was differentiated ...
    np.testing.assert_array_equal(run.theta_path, np.tile(scenario.theta0, (60, 1)))
    opt = rfggd_module.RFGGD(scenario, 1, config.adapt_settings())
    for k in (0, 30, 59):  # ... and its reward gradient is zero
        x = run.roll.x[k, 0]
        cur = opt.differentiate(opt.problem.evaluate(scenario.theta0, x0=x, k0=k)[0])
        assert cur.case == 1
        np.testing.assert_array_equal(cur.direction, np.zeros_like(cur.direction))


@pytest.mark.slow
def test_the_readme_horizon_table() -> None:
    """Every row of the README's table (feasible steps, reward mean and sum to their digits)
    and the "+21 % reward" of the scenario table."""
    config = load_config(LF)
    result = run_compare(config, horizons=[0, 1, 5, 10, 20, 30])
    readme = readme_horizon_rows()
    assert sorted(readme) == [0, 1, 5, 10, 20, 30]
    for row in result.rows:
        steps, mean, total = readme[row["horizon"]]
        assert str(row["feasible_steps"]) == steps
        assert f"{row['reward_mean']:.4f}" == mean and f"{row['reward_sum']:.1f}" == total
    best = max(row["reward_mean"] for row in result.rows)
    assert round(100 * (best / result.rows[0]["reward_mean"] - 1)) == 21


# -- the online trust radius is floored at trust_radius_min -----------------------------------


def test_online_trust_radius_never_drops_below_its_minimum(monkeypatch) -> None:
    """Every radius an online step starts from, every radius it tries and every radius it
    hands on is ≥ trust_radius_min; the floor is reached (a step that rejects every candidate
    shrinks the radius, floored); the radius only changes as the update rule says."""
    overrides = [
        "steps=60", "adaptation.horizon=5", "adaptation.starts=0",
        "adaptation.trust_radius=0.02", "adaptation.trust_radius_min=0.02",
        "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}",
    ]  # fmt: skip
    config = load_config(LF, overrides)
    s = config.adapt_settings()
    calls: list[dict[str, Any]] = []
    original_once, original_backtrack = online_module.adapt_once, rfggd_module.backtrack

    def backtrack(current: Any, radius: float, **options: Any) -> Any:
        out = original_backtrack(current, radius, **options)
        calls[-1]["steps"].append((radius, out))
        return out

    def adapt_once(
        opt: Any, theta: Any, x: Any, k: int, radius: float, ahead: Any, **kw: Any
    ) -> Any:
        calls.append({"in": radius, "steps": []})
        result = original_once(opt, theta, x, k, radius, ahead, **kw)
        calls[-1]["out"] = result[1]
        return result

    monkeypatch.setattr(online_module, "adapt_once", adapt_once)
    monkeypatch.setattr(rfggd_module, "backtrack", backtrack)
    run = run_online(build_scenario(config), 60, 5, s)
    assert run.rejected > 0 and run.accepted > 0
    floor = s.trust_radius_min
    for call in calls:
        assert call["in"] >= floor and call["out"] >= floor
        radius = call["in"]
        for start, step in call["steps"]:
            assert start == radius
            assert all(trial.radius >= floor for trial in step.trials)
            if step.accepted is not None:
                radius = min(step.accepted.radius * s.grow, s.trust_radius_max)
            elif any(trial.ascent for trial in step.trials):
                last = [trial for trial in step.trials if trial.ascent][-1]
                radius = max(last.radius * s.shrink, floor)
        assert call["out"] == radius
    floored = [c for c in calls if c["steps"] and c["steps"][-1][1].accepted is None and c[
        "out"] == floor and any(t.ascent for t in c["steps"][-1][1].trials)]  # fmt: skip
    assert floored, "no step rejected every candidate at the floor: the test proves nothing"
    for call in floored:  # tried at the floor, rejected: the radius stays at the floor
        last = [t for t in call["steps"][-1][1].trials if t.ascent][-1]
        assert last.radius * s.shrink < floor


# -- rfggd run DIR/config.yaml repeats the run ---------------------------------------------------

REPEATED = ["car_run", "car_system_run", "lfs_run", "di_run"]
REPEATED_SLOW = ["lf_run", "acc_run", "lf_bounded"]  # the leader-follower's rerun: test_faults


def check_repeated(shipped_runs: dict, name: str, tmp_path: Path) -> None:
    first = shipped_runs[name]["dir"]
    again = tmp_path / "again"
    result = invoke("run", first / "config.yaml", "--out", again, "-q")
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in first.iterdir())
    assert sorted(p.name for p in again.iterdir()) == names
    for file in names:
        if file == "metrics.json":
            continue
        assert (again / file).read_bytes() == (first / file).read_bytes(), file
        if file in shipped_runs[name]["drawn"]:
            fig.assert_same_drawing(drawn(again / file), shipped_runs[name]["drawn"][file])
    m1, m2 = (json.loads((d / "metrics.json").read_text()) for d in (first, again))
    assert m1.pop("wall_seconds") > 0 and m2.pop("wall_seconds") > 0
    assert m1.pop("compute_seconds", 1.0) > 0 and m2.pop("compute_seconds", 1.0) > 0  # sweeps
    p1, p2 = m1.pop("provenance"), m2.pop("provenance")  # when and how each was started
    assert {k: v for k, v in p1.items() if k not in ("started", "command")} == {
        k: v for k, v in p2.items() if k not in ("started", "command")
    }
    assert m1 == m2
    assert math.isfinite(m2["time_to_infeasibility"])


@pytest.mark.parametrize("name", REPEATED)
def test_run_of_the_run_directorys_config_repeats_it(shipped_runs, name, tmp_path) -> None:
    check_repeated(shipped_runs, name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", REPEATED_SLOW)
def test_run_of_the_run_directorys_config_repeats_it_slow(shipped_runs, name, tmp_path) -> None:
    check_repeated(shipped_runs, name, tmp_path)

"""Monte Carlo over a wrong model (uncertainty block), the robustness margin and robust RFGGD.

Samples are real rollouts of the real controller; the Dask path runs on a real local cluster
(slow marker). Hand-derived cases: the car pushed onto its model's front boundary is unsafe at
step 1 when the true front vehicle is slower, and safe when it is faster.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli import samples as samples_module
from rfggd_cli.adapt.assess import assess_rollout
from rfggd_cli.adapt.robust import (
    INFEASIBLE,
    NONE,
    UNSAFE,
    RobustRFGGD,
    barrier_gradient,
    robust_better,
    sample_events,
)
from rfggd_cli.artifacts import read_csv
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import config_to_dict, load_config, parse_config
from rfggd_cli.errors import ConfigError
from rfggd_cli.plots.robustness import failure_cdfs
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.uncertainty import auto_workers, run_robustness
from tests.paths import CONFIGS

runner = CliRunner()


# the closed-loop functions of rfggd_cli.samples, given what a config says
def acc_yaml(adaptation: str) -> str:
    """configs/acc.yaml with its ``adaptation:`` block replaced by the line ``adaptation``."""
    text, n = re.subn(r"^adaptation:\n(?:  .*\n)+", adaptation + "\n",
                      (CONFIGS / "acc.yaml").read_text(), flags=re.M)  # fmt: skip
    assert n == 1
    return text


def draw(config, scenario, indices, *, seed):
    model = config.uncertainty.sample_model()
    return samples_module.draw(model, scenario, indices, steps=config.steps, seed=seed)


def rollout_samples(config, scenario, theta, samples, *, record=False):
    backend = config.controller.backend
    return samples_module.rollout_samples(
        scenario, theta, samples, steps=config.steps, backend=backend, record=record
    )


def truth_of(config, scenario, samples):
    return samples_module.truth_of(scenario, samples)


def robust_rfggd(config, scenario):
    u, a = config.uncertainty, config.adaptation
    return RobustRFGGD(scenario, config.steps, model=u.sample_model(), seed=u.seed,
                       robust=a.robust.settings(), settings=config.adapt_settings())  # fmt: skip


def acc(steps=200, **uncertainty):
    data = config_to_dict(load_config(CONFIGS / "acc.yaml"))
    data.pop("sweep", None)
    data["steps"] = steps
    data["controller"]["params"] = {"alpha": 5.0, "k": 5.0}
    data["adaptation"] = {"method": "none"}
    data["uncertainty"] = uncertainty
    return parse_config(data)


def lf(steps=150, **uncertainty):
    data = config_to_dict(load_config(CONFIGS / "leader_follower.yaml"))
    data.pop("sweep", None)
    data["steps"] = steps
    data["adaptation"] = {"method": "none"}
    data["uncertainty"] = uncertainty
    return parse_config(data)


def car(c_true, steps=150):
    return parse_config(
        {
            "scenario": "car",
            "dt": 0.01,
            "steps": steps,
            "car": {"x0": 0.5, "c": 0.3},
            "controller": {"params": {"a": 100.0, "b": 100.0}},
            "uncertainty": {"mismatch": {"c": [c_true, c_true]}, "samples": 3},
        }
    )


# -------------------------------------------------------------------------------------------
# The true system of a sample
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make, uncertainty",
    [
        (acc, {"mismatch": {"M": [1650.0, 1650.0], "f1": [5.0, 5.0]}, "disturbance": {"v": 0.0}}),
        (acc, {"x0": {"v": [20.0, 20.0]}, "disturbance": {"z": 0.0}}),
        (lf, {"mismatch": {"leader_amplitude_y": [12.0, 12.0]}}),
    ],
)
def test_point_ranges_and_zero_noise_are_the_nominal_system_bit_for_bit(make, uncertainty):
    config = make(**uncertainty, samples=4)
    scenario = build_scenario(config)
    samples = draw(config, scenario, range(4), seed=7)
    mc = rollout_samples(config, scenario, scenario.theta0, samples, record=True)
    plain = rollout(scenario, scenario.theta0, config.steps, record=True)
    for k in range(4):
        assert np.array_equal(mc.x[:, k], plain.x[:, 0])
        assert np.array_equal(mc.z[:, k], plain.z[:, 0], equal_nan=True)
    assert (mc.time_to_infeasibility == plain.time_to_infeasibility[0]).all()


def test_a_sample_is_the_same_whatever_batch_draws_it():
    config = acc(mismatch={"M": [1500, 1800]}, disturbance={"v": 0.05}, x0={"z": [90, 110]})
    scenario = build_scenario(config)
    whole = draw(config, scenario, range(6), seed=3)
    part = draw(config, scenario, [4, 5], seed=3)
    assert np.array_equal(whole.constants["M"][4:], part.constants["M"])
    assert np.array_equal(whole.x0[4:], part.x0)
    assert np.array_equal(whole.noise[:, 4:], part.noise)
    assert 1500 <= whole.constants["M"].min() and whole.constants["M"].max() <= 1800
    assert np.allclose(np.std(whole.noise[..., 0]), 0.05, rtol=0.1)  # σ_v on v only
    assert not whole.noise[..., 1].any()


def test_mismatch_changes_the_true_dynamics_not_the_controller():
    """A heavier true car accelerates less under the same force: v after one step is
    v₀ + Δt (u − F_r(v₀))/M_true with the QP's u from the nominal model."""
    config = acc(steps=1, mismatch={"M": [1800.0, 1800.0]}, samples=1)
    scenario = build_scenario(config)
    samples = draw(config, scenario, [0], seed=0)
    mc = rollout_samples(config, scenario, scenario.theta0, samples, record=True)
    plain = rollout(scenario, scenario.theta0, 1, record=True)
    u = plain.z[0, 0, 0]
    assert mc.z[0, 0, 0] == u  # same state, same nominal QP
    v0, dt = 20.0, config.dt
    drag = 0.1 + 5.0 * v0 + 0.25 * v0**2
    assert mc.x[1, 0, 0] == pytest.approx(v0 + dt * (u - drag) / 1800.0, rel=1e-12)
    assert plain.x[1, 0, 0] == pytest.approx(v0 + dt * (u - drag) / 1650.0, rel=1e-12)


def test_car_with_a_slower_true_front_vehicle_is_unsafe_at_step_one():
    """a = b = 1/Δt puts the car on the model's front boundary 1 + 0.3 t₁ after one step; the
    true front at 1 + 0.2 t₁ is behind it: h₂ = (0.2 − 0.3) t₁ = −0.001 at step 1."""
    config = car(0.2)
    scenario = build_scenario(config)
    samples = draw(config, scenario, range(3), seed=0)
    roll = rollout_samples(config, scenario, scenario.theta0, samples, record=True)
    assert (roll.time_to_unsafe == 1).all()
    assert (roll.time_to_infeasibility == 142).all()  # the QP does not notice
    x1 = roll.x[1, 0, 0]
    assert 1.0 + 0.2 * 0.01 - x1 == pytest.approx(-0.001, abs=1e-12)


def test_a_plugin_spec_that_defines_its_constants_itself_is_sampled_like_a_built_in():
    """A plain ScenarioSpec subclass with ``constants`` and ``with_constants`` of its own (not a
    ScenarioWithConstants: a plugin written for rfggd 0.1) gets its true systems drawn and
    rolled out exactly as the built-in car does."""
    import dataclasses

    from rfggd_cli.config.registry import register_scenario, unregister_scenario
    from rfggd_cli.scenarios import ScenarioSpec
    from rfggd_cli.scenarios import car as car_module

    class PlainCarSpec(ScenarioSpec):
        def constants(self, block):
            return {"c": float(block.c)}

        def with_constants(self, scenario, values):
            return car_module.CarSpec.with_constants(self, scenario, values)

    fields = {
        f.name: getattr(car_module.SCENARIO, f.name) for f in dataclasses.fields(ScenarioSpec)
    }
    register_scenario(PlainCarSpec(**{**fields, "name": "plain_car"}))
    try:
        data = config_to_dict(car(0.2))
        data["plain_car"] = data.pop("car")
        plain = parse_config({**data, "scenario": "plain_car"})
        rows = {
            name: run_robustness(config, {"initial": np.array([100.0, 100.0])}).rows
            for name, config in (("car", car(0.2)), ("plain_car", plain))
        }
    finally:
        unregister_scenario("plain_car")
    assert rows["plain_car"] == rows["car"]
    assert {row[5] for row in rows["car"]} == {"1"}  # unsafe at step 1 (the test above)


def test_car_with_a_faster_true_front_vehicle_stays_safe():
    config = car(0.4)
    scenario = build_scenario(config)
    samples = draw(config, scenario, range(3), seed=0)
    roll = rollout_samples(config, scenario, scenario.theta0, samples)
    assert (roll.time_to_unsafe == config.steps + 1).all()


# -------------------------------------------------------------------------------------------
# The Monte Carlo evaluation: rows, chunks, seeds, resume
# -------------------------------------------------------------------------------------------


def mc_config(**extra):
    return acc(
        steps=400,
        mismatch={"M": [1500, 1800], "f1": [4, 6], "f2": [0.2, 0.3]},
        disturbance={"v": 0.05},
        samples=24,
        seed=5,
        **extra,
    )


THETAS = {"initial": np.array([5.0, 5.0]), "gentle": np.array([0.3, 1.0])}


def test_seeded_evaluation_is_reproducible_and_the_seed_matters():
    a = run_robustness(mc_config(), THETAS)
    b = run_robustness(mc_config(), THETAS)
    assert a.rows == b.rows
    data = config_to_dict(mc_config())
    data["uncertainty"]["seed"] = 6
    c = run_robustness(parse_config(data), THETAS)
    assert c.rows != a.rows


def test_chunk_size_does_not_change_a_byte(tmp_path):
    whole = run_robustness(mc_config(chunk_size=24), THETAS, out_dir=tmp_path / "one")
    data = config_to_dict(mc_config(chunk_size=5))
    parts = run_robustness(parse_config(data), THETAS, out_dir=tmp_path / "five")
    assert parts.computed_chunks == 5
    one = (tmp_path / "one" / "robustness.csv").read_bytes()
    five = (tmp_path / "five" / "robustness.csv").read_bytes()
    assert sorted(one.splitlines()[1:]) == sorted(five.splitlines()[1:])
    assert whole.summary == parts.summary


def test_summary_counts_feasible_and_safe_samples():
    found = run_robustness(mc_config(), THETAS)
    cols = found.columns
    for label, summary in found.summary.items():
        mine = [r for r in found.rows if r[cols.index("theta")] == label]
        T = np.array([int(r[cols.index("time_to_infeasibility")]) for r in mine])
        assert summary["samples"] == 24
        assert summary["feasible_fraction"] == pytest.approx(np.mean(T >= 400))
        assert summary["time_to_infeasibility_q05"] == pytest.approx(np.quantile(T, 0.05))
    # α = 5 runs into the braking limit on every sample; the gentle θ never does
    assert found.summary["initial"]["feasible_fraction"] == 0.0
    assert found.summary["gentle"]["feasible_fraction"] == 1.0


def test_an_interrupted_evaluation_resumes_from_its_chunks(tmp_path):
    config = parse_config(config_to_dict(mc_config(chunk_size=6)))
    first = run_robustness(config, THETAS, out_dir=tmp_path)
    before = (tmp_path / "robustness.csv").read_bytes()
    (tmp_path / "robustness_chunks" / "chunk-00002.csv").unlink()
    (tmp_path / "robustness.csv").unlink()
    again = run_robustness(config, THETAS, out_dir=tmp_path, resume=True)
    assert (again.computed_chunks, again.resumed_chunks) == (1, 3)
    assert (tmp_path / "robustness.csv").read_bytes() == before
    assert again.rows == first.rows
    other = {"initial": np.array([4.0, 5.0])}  # a different plan is not resumed: refused
    with pytest.raises(ConfigError, match="a Monte Carlo evaluation of a different config"):
        run_robustness(config, other, out_dir=tmp_path, resume=True)
    assert (tmp_path / "robustness.csv").read_bytes() == before  # nothing of it lost
    fresh = run_robustness(config, other, out_dir=tmp_path)  # not resumed: computed afresh
    assert fresh.resumed_chunks == 0 and fresh.computed_chunks == 4


def test_overwrite_then_an_interrupted_run_resumes_with_its_own_samples(tmp_path, monkeypatch):
    """Run A, then ``--overwrite`` with config B (other samples) interrupted after its first
    Monte Carlo chunk, then ``--resume`` of B: robustness.csv holds B's rows only, the bytes
    of an uninterrupted B run (A's chunk files must not be taken for B's)."""
    import yaml

    from rfggd_cli.chunks import ChunkStore

    paths = {}
    for name, seed in (("a", 5), ("b", 6)):
        data = config_to_dict(mc_config(chunk_size=6))
        data["uncertainty"]["seed"] = seed
        paths[name] = tmp_path / f"{name}.yaml"
        paths[name].write_text(yaml.safe_dump(data, sort_keys=False))
    run_dir, clean = tmp_path / "run", tmp_path / "clean"

    def rfggd(*args: str) -> int:
        return runner.invoke(app, ["run", *args, "-q"]).exit_code

    assert rfggd(str(paths["a"]), "--out", str(run_dir)) == 0
    assert len(list((run_dir / "robustness_chunks").glob("chunk-*.csv"))) == 4
    save, saved = ChunkStore.save, []

    def interrupted_after_one(store, i, rows):
        if store.directory is not None and store.directory.name == "robustness_chunks" and saved:
            raise KeyboardInterrupt
        save(store, i, rows)
        saved.append(i)

    monkeypatch.setattr(ChunkStore, "save", interrupted_after_one)
    assert rfggd(str(paths["b"]), "--out", str(run_dir), "--overwrite") == 130
    assert saved == [0] and (run_dir / "INTERRUPTED").is_file()
    monkeypatch.setattr(ChunkStore, "save", save)
    assert rfggd(str(paths["b"]), "--out", str(run_dir), "--resume") == 0
    assert rfggd(str(paths["b"]), "--out", str(clean)) == 0
    resumed = json.loads((run_dir / "metrics.json").read_text())["robustness_chunks"]
    assert resumed == {"computed": 3, "resumed": 1}
    ours = (run_dir / "robustness.csv").read_bytes()
    assert ours == (clean / "robustness.csv").read_bytes()


def test_a_resume_is_refused_before_anything_is_written_when_it_cannot_be_a_resume(tmp_path):
    """``--resume`` of a directory holding another config's run, or a Monte Carlo plan that
    cannot be read: exit 2 naming the problem, and no file of the directory changes."""
    import yaml

    paths = {}
    for name, seed in (("a", 5), ("b", 6)):
        data = config_to_dict(mc_config(chunk_size=6))
        data["uncertainty"]["seed"] = seed
        paths[name] = tmp_path / f"{name}.yaml"
        paths[name].write_text(yaml.safe_dump(data, sort_keys=False))
    run_dir = tmp_path / "run"
    assert runner.invoke(app, ["run", str(paths["a"]), "--out", str(run_dir), "-q"]).exit_code == 0

    def snapshot() -> dict:
        return {p.relative_to(run_dir): p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}

    def refused_unchanged(config: Path, message: str) -> None:
        before = snapshot()
        result = runner.invoke(app, ["run", str(config), "--out", str(run_dir), "--resume"])
        assert result.exit_code == 2
        assert message in " ".join(result.output.split())
        assert snapshot() == before

    refused_unchanged(
        paths["b"], f"{run_dir}: --resume: this directory holds a run of a different config"
    )
    plan = run_dir / "robustness_chunks" / "plan.json"
    plan.write_text("{not json")
    refused_unchanged(paths["a"], f"{plan}: unreadable Monte Carlo plan; rerun with --overwrite")


@pytest.mark.slow
def test_dask_workers_give_the_in_process_bytes(tmp_path):
    config = parse_config(config_to_dict(mc_config(chunk_size=6)))
    run_robustness(config, THETAS, out_dir=tmp_path / "local")
    found = run_robustness(config, THETAS, out_dir=tmp_path / "dask", workers=2)
    assert found.computed_chunks == 4
    local = (tmp_path / "local" / "robustness.csv").read_bytes()
    assert (tmp_path / "dask" / "robustness.csv").read_bytes() == local


@pytest.mark.slow
def test_a_large_evaluation_starts_a_local_cluster_itself_with_the_same_bytes(
    tmp_path, monkeypatch
):
    """Above AUTO_DASK_SAMPLE_STEPS (lowered here: 2 θ × 24 samples × 400 steps = 19 200), an
    evaluation without --workers/--scheduler runs on a local cluster, rows unchanged, and
    the run says where it ran."""
    import rfggd_cli.uncertainty as unc

    config = parse_config(config_to_dict(mc_config(chunk_size=6)))
    local = run_robustness(config, THETAS, out_dir=tmp_path / "local")
    assert local.auto_workers is None  # 19 200 steps: far below the real threshold
    monkeypatch.setattr(unc, "AUTO_DASK_SAMPLE_STEPS", 19_200)
    found = run_robustness(config, THETAS, out_dir=tmp_path / "auto")
    assert found.auto_workers == min(os.cpu_count() or 1, 4) and found.computed_chunks == 4
    assert (tmp_path / "auto" / "robustness.csv").read_bytes() == (
        tmp_path / "local" / "robustness.csv"
    ).read_bytes()


def test_when_an_evaluation_is_large_enough_for_a_local_cluster(monkeypatch):
    """auto_workers: at least AUTO_DASK_SAMPLE_STEPS closed-loop steps (samples × θs × steps)
    over at least two chunks, several cores, and ``uncertainty.auto_workers`` not false."""
    import rfggd_cli.uncertainty as unc

    monkeypatch.setattr(unc.os, "cpu_count", lambda: 2)

    def sized(samples: int):
        return acc(steps=400, mismatch={"M": [1500, 1800]}, samples=samples)

    big = sized(25_000)  # 25 000 samples × 400 steps = 1e7 per θ
    assert unc.AUTO_DASK_SAMPLE_STEPS == 10_000_000
    assert auto_workers(big, 1, 40) == 2
    assert auto_workers(sized(24_999), 1, 40) is None  # 9 999 600 steps
    assert auto_workers(sized(12_500), 2, 20) == 2  # two θs: 1e7
    assert auto_workers(big, 1, 1) is None  # one chunk: nothing to share
    data = config_to_dict(big)
    data["uncertainty"]["auto_workers"] = False
    assert auto_workers(parse_config(data), 1, 40) is None
    monkeypatch.setattr(unc.os, "cpu_count", lambda: 1)
    assert auto_workers(big, 1, 40) is None


def test_run_prints_the_robustness_of_every_theta(tmp_path):
    text = acc_yaml("adaptation: {method: none}").replace("steps: 1000", "steps: 400")
    text = text.replace("params: {alpha: 1.0, k: 5.0}", "params: {alpha: 5.0, k: 5.0}")
    text += "uncertainty: {mismatch: {M: [1500, 1800]}, samples: 10}\n"
    path = tmp_path / "acc.yaml"
    path.write_text(text)
    out = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "run")])
    assert out.exit_code == 0, out.output
    summary = json.loads((tmp_path / "run" / "metrics.json").read_text())["robustness"]
    s = summary["initial"]
    line = (
        f"on 10 samples of the true system: initial θ feasible {100 * s['feasible_fraction']:.1f}"
        f" %, safe {100 * s['safe_fraction']:.1f} %; 5 % quantiles: infeasible at "
        f"{s['time_to_infeasibility_q05']:g}, unsafe at {s['time_to_unsafe_q05']:g} steps"
    )
    assert line in out.output.splitlines()
    assert s["feasible_fraction"] == 0.0 and 250 < s["time_to_infeasibility_q05"] < 350


# -------------------------------------------------------------------------------------------
# Bad uncertainty blocks: exit 2, one line naming the key
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "block, key",
    [
        ("{mismatch: {M: [1800, 1500]}}", "uncertainty.mismatch.M"),
        ("{x0: {z: [110, 90]}}", "uncertainty.x0.z"),
        ("{mismatch: {mass: [1500, 1800]}}", "uncertainty.mismatch.mass"),
        ("{disturbance: {speed: 0.1}}", "uncertainty.disturbance.speed"),
        ("{x0: {w: [0, 1]}}", "uncertainty.x0.w"),
        ("{disturbance: {v: -0.1}}", "uncertainty.disturbance.v"),
        ("{samples: 0}", "uncertainty.samples"),
    ],
)
def test_bad_uncertainty_blocks_exit_2_naming_the_key(tmp_path, block, key):
    text = (CONFIGS / "acc.yaml").read_text() + f"uncertainty: {block}\n"
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "run")])
    assert out.exit_code == 2, out.output
    assert key in out.output
    assert "Traceback" not in out.output
    assert not (tmp_path / "run").exists()


def test_robust_adaptation_without_an_uncertainty_block_exits_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(acc_yaml("adaptation: {method: rfggd, robust: {samples: 4}}"))
    out = runner.invoke(app, ["validate", str(path)])
    assert out.exit_code == 2
    assert "adaptation.robust: needs an uncertainty block" in out.output


def test_unknown_leader_constant_lists_the_constants(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        (CONFIGS / "leader_follower.yaml").read_text()
        + "uncertainty: {mismatch: {leader_amplitude: [10, 14]}}\n"
    )
    out = runner.invoke(app, ["validate", str(path)])
    assert out.exit_code == 2
    assert "uncertainty.mismatch.leader_amplitude" in out.output
    assert "leader_amplitude_y" in out.output


# -------------------------------------------------------------------------------------------
# The robustness margin ε
# -------------------------------------------------------------------------------------------


def test_margin_lowers_every_cbf_row_by_epsilon_and_nothing_else():
    base = config_to_dict(load_config(CONFIGS / "leader_follower.yaml"))
    base["controller"]["input_bounds"] = {"v": [-4, 4]}
    plain = build_scenario(parse_config(base))
    base["controller"]["margin"] = 0.25
    margin = build_scenario(parse_config(base))
    x = np.array([[0.0, 0.2, 0.1, 1.0, 0.3], [0.1, 0.0, -0.2, 1.5, -0.4]])
    th = np.broadcast_to(plain.theta0, (2, 4))
    G0, h0 = plain.controller.constraints(0.1, x, th)
    G1, h1 = margin.controller.constraints(0.1, x, th)
    assert np.array_equal(G0, G1)
    # rows: cbf_h1, cbf_h2, cbf_h3, clf_V, v_max, v_min
    assert np.allclose(h0 - h1, [[0.25, 0.25, 0.25, 0, 0, 0]] * 2, atol=1e-15)


def test_tuned_margin_is_a_parameter_with_its_own_box_and_gradient():
    base = config_to_dict(load_config(CONFIGS / "acc.yaml"))
    base["controller"].update(margin=0.1, tune_margin=True, margin_max=0.5)
    s = build_scenario(parse_config(base))
    assert s.param_names == ("alpha", "k", "margin")
    assert s.theta0[-1] == 0.1 and list(s.bounds[-1]) == [0.0, 0.5]
    x = np.array([[20.0, 100.0]])
    th = s.theta0[None].copy()
    _, h = s.controller.constraints(0.0, x, th)
    th[0, 2] += 1e-3
    _, h2 = s.controller.constraints(0.0, x, th)
    assert np.allclose((h2 - h)[0] / 1e-3, [-1.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_a_margin_keeps_the_car_safe_against_a_slower_front_vehicle():
    """ε in ḣ₂ ≥ −b h₂ + ε keeps the car ε/b behind the model's boundary after the first step;
    for ε/b above the mismatch (0.3 − 0.2)·t the true h₂ stays positive longer."""
    data = config_to_dict(car(0.29))
    no_margin = build_scenario(parse_config(data))
    samples = draw(parse_config(data), no_margin, range(1), seed=0)
    assert rollout_samples(parse_config(data), no_margin, no_margin.theta0,
                           samples).time_to_unsafe[0] == 1  # fmt: skip
    data["controller"]["margin"] = 0.5
    config = parse_config(data)
    scenario = build_scenario(config)
    roll = rollout_samples(config, scenario, scenario.theta0, samples)
    # after k steps the car sits ε/b = 0.005 behind 1 + 0.3 t; the true front 1 + 0.29 t is
    # behind that once 0.01 t > 0.005, i.e. t > 0.5 s (step 50)
    assert roll.time_to_unsafe[0] == pytest.approx(51, abs=1)


# -------------------------------------------------------------------------------------------
# Robust RFGGD
# -------------------------------------------------------------------------------------------


def car_events(c_true):
    config = car(c_true)
    scenario = build_scenario(config)
    samples = draw(config, scenario, range(3), seed=0)
    roll = rollout_samples(config, scenario, scenario.theta0, samples, record=True)
    per = assess_rollout(scenario, roll, config.steps)
    return sample_events(scenario, truth_of(config, scenario, samples), roll, per, config.steps)


def test_sample_events_name_the_first_failure():
    unsafe = car_events(0.2)  # h₂ = −0.001 at step 1 (above), the QP fails at 142
    assert all(e.kind == UNSAFE and e.E == 1 and e.barrier == 1 for e in unsafe)
    assert unsafe[0].measure == pytest.approx(0.001, abs=1e-12)
    infeasible = car_events(0.4)  # safe until the QP fails at 142
    assert all(e.kind == INFEASIBLE and e.E == 142 and e.measure > 0 for e in infeasible)
    assert UNSAFE < INFEASIBLE < NONE


def test_barrier_gradient_matches_the_analytic_one():
    scenario = build_scenario(lf())
    x = np.array([0.1, 0.2, 0.3, 1.4, -0.5])
    for j, h in enumerate(scenario.controller.barriers):
        _, _, grad = h.value_and_grads(0.0, x[None])
        assert np.allclose(barrier_gradient(scenario, j, 0.0, x), grad[0], rtol=1e-6, atol=1e-8)


def test_robust_order_puts_safety_first():
    from types import SimpleNamespace

    from rfggd_cli.adapt.robust import Event, RobustAssessment

    def ra(kinds, Ts):
        events = [Event(T, k, 0.1) for k, T in zip(kinds, Ts, strict=True)]
        samples = [SimpleNamespace(T=T, reward=0.0) for T in Ts]
        return RobustAssessment(np.zeros(2), samples, events, 0, 100)

    safe_infeasible = ra([INFEASIBLE, NONE], [10, 100])
    unsafe_feasible = ra([UNSAFE, NONE], [50, 100])
    assert robust_better(safe_infeasible, unsafe_feasible, 100)
    assert not robust_better(unsafe_feasible, safe_infeasible, 100)
    longer = ra([INFEASIBLE, NONE], [20, 100])
    assert robust_better(longer, safe_infeasible, 100)


def test_robust_rfggd_on_the_acc_is_never_worse_than_its_start(tmp_path):
    """From α = 5 (the braking limit on every sample): robust RFGGD on 4 samples reaches a θ
    feasible on more fresh samples, losing no safe one."""
    data = config_to_dict(mc_config())
    data["adaptation"] = {"method": "rfggd", "iterations": 5,
                          "robust": {"samples": 4, "verify": 8, "iterations": 4}}  # fmt: skip
    config = parse_config(data)
    scenario = build_scenario(config)
    robust = robust_rfggd(config, scenario)
    start = robust.assess(scenario.theta0, robust.sample_set(99, 16))
    result = robust.run(scenario.theta0)
    end = robust.assess(result.theta, robust.sample_set(99, 16))
    assert start.feasible == 0 and end.feasible >= 4 and end.safe >= start.safe
    assert result.history[0].accepted and any(c.accepted for c in result.history[1:])


def test_run_with_an_uncertainty_block_writes_robustness_artifacts(tmp_path):
    text = acc_yaml(
        "adaptation: {method: rfggd, iterations: 5, robust: {samples: 4, verify: 8, iterations: 2}}"
    ).replace("steps: 1000", "steps: 400")
    text = text.replace("params: {alpha: 1.0, k: 5.0}", "params: {alpha: 5.0, k: 5.0}")
    text += "uncertainty: {mismatch: {M: [1500, 1800]}, disturbance: {v: 0.05}, samples: 30}\n"
    path = tmp_path / "acc.yaml"
    path.write_text(text)
    out = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "run"), "-q"])
    assert out.exit_code == 0, out.output
    run = tmp_path / "run"
    table = read_csv(run / "robustness.csv")
    assert set(table["theta"]) == {"initial", "adapted", "robust"}
    assert len(table["theta"]) == 90
    assert (run / "robustness.png").stat().st_size > 10_000
    assert (run / "robust_iterations.csv").exists()
    metrics = json.loads((run / "metrics.json").read_text())
    summary = metrics["robustness"]
    assert summary["initial"]["feasible_fraction"] == 0.0
    assert summary["robust"]["feasible_fraction"] >= summary["adapted"]["feasible_fraction"]
    for label in ("initial", "adapted", "robust"):
        assert summary[label]["samples"] == 30
    assert Path(run / "robustness_chunks").is_dir()
    cdfs = failure_cdfs(run / "robustness.csv", 400)
    for label in ("initial", "adapted", "robust"):
        assert cdfs[label]["infeasible"][-1] == pytest.approx(
            1 - summary[label]["feasible_fraction"]
        )
        assert cdfs[label]["unsafe"][-1] == pytest.approx(1 - summary[label]["safe_fraction"])
    # α = 5 fails near step 303 on every sample (the nominal 303, mass and drag moving it)
    first = int(np.argmax(cdfs["initial"]["infeasible"] > 0))
    assert 250 < first < 350


def test_batched_assessment_of_many_thetas_equals_one_at_a_time():
    data = config_to_dict(mc_config())
    data["adaptation"] = {"method": "rfggd", "robust": {"samples": 5}}
    config = parse_config(data)
    scenario = build_scenario(config)
    robust = robust_rfggd(config, scenario)
    samples = robust.sample_set(3, 5)
    thetas = np.array([[5.0, 5.0], [0.3, 1.0], [2.0, 0.1]])
    many = robust.assess_many(thetas, samples)
    for theta, a in zip(thetas, many, strict=True):
        one = robust.assess(theta, samples)
        assert a.events == one.events
        assert [s.T for s in a.samples] == [s.T for s in one.samples]
        assert a.reward == one.reward and a.rep == one.rep


def corrupt(path: Path, how: str) -> None:
    """Spoil a chunk file the ways a crash, a full disk or a stray edit does."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if how == "cut in a row":
        path.write_text(text[: len(text) - len(lines[-1]) // 2], encoding="utf-8")
    elif how == "rows missing":  # cut at a row boundary: the last θ's row of a sample gone
        path.write_text("".join(lines[:-1]), encoding="utf-8")
    elif how == "other columns":
        path.write_text("theta,sample\n" + "".join(lines[1:]), encoding="utf-8")
    elif how == "a row of other width":
        path.write_text("".join(lines[:-1]) + lines[-1].replace(",", ",,", 1), encoding="utf-8")
    elif how == "garbage":
        path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe" * 10)
    elif how == "empty":
        path.write_text("", encoding="utf-8")


def test_unreadable_monte_carlo_chunks_are_recomputed_and_the_resume_is_byte_identical(
    tmp_path,
):
    """A resumed run recomputes every Monte Carlo chunk file that does not parse as its chunk
    (one line each says which and why) and ends with the bytes of the uninterrupted run; two θ
    per sample, so a chunk holds two rows per sample."""
    import shutil

    import yaml

    data = config_to_dict(car(0.3))
    data["uncertainty"] = {"mismatch": {"c": [0.25, 0.35]}, "samples": 12, "chunk_size": 2}
    data["adaptation"] = {"method": "rfggd", "iterations": 3}
    config = tmp_path / "car.yaml"
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    ref, run_dir = tmp_path / "ref", tmp_path / "run"
    assert runner.invoke(app, ["run", str(config), "--out", str(ref), "-q"]).exit_code == 0
    shutil.copytree(ref, run_dir)
    chunks = run_dir / "robustness_chunks"
    hows = ["cut in a row", "rows missing", "other columns", "a row of other width", "garbage"]
    for i, how in enumerate(hows):
        corrupt(chunks / f"chunk-{i:05d}.csv", how)
    (run_dir / "metrics.json").unlink()
    (run_dir / "robustness.csv").unlink()
    result = runner.invoke(app, ["run", str(config), "--out", str(run_dir), "--resume"])
    assert result.exit_code == 0, result.output
    rows = 2 * 2  # two samples, two θ (initial, adapted)
    assert result.stdout.splitlines()[:5] == [
        "Monte Carlo chunk 0: unreadable (cut short in a row), recomputed",
        f"Monte Carlo chunk 1: unreadable ({rows - 1} rows, expected {rows}), recomputed",
        "Monte Carlo chunk 2: unreadable (not this work's header), recomputed",
        f"Monte Carlo chunk 3: unreadable (row {rows} has 10 cells, expected 9), recomputed",
        "Monte Carlo chunk 4: unreadable (not UTF-8 text at byte 0), recomputed",
    ]
    m = json.loads((run_dir / "metrics.json").read_text())
    assert m["robustness_chunks"] == {"computed": 5, "resumed": 1}
    for path in sorted(ref.rglob("*")):
        if path.is_file() and path.name not in ("metrics.json", ".rfggd-artifacts"):
            assert (run_dir / path.relative_to(ref)).read_bytes() == path.read_bytes(), path
    ours = json.loads((ref / "metrics.json").read_text())
    for key in ("wall_seconds", "robustness_chunks", "provenance"):
        ours.pop(key), m.pop(key)
    assert m == ours


def test_a_drawn_constant_of_an_expression_system_replaces_that_constant() -> None:
    """The compiled parts took the constants in sorted order while ``with_constants`` named
    them in the block's order: a drawn ``tau`` of the ACC (sorted 6th, declared 8th) replaced
    ``vd``, and the barrier z − τ v did not move."""
    sc = build_scenario(load_config(CONFIGS / "acc.yaml"))
    x = np.array([[20.0, 100.0]])
    true = sc.with_constants(sc, {"tau": np.array([3.0])})
    np.testing.assert_allclose(true.controller.barriers[0].value(0.0, x), [100.0 - 3.0 * 20.0])
    assert true.dynamics.consts[list(sc.info["constants"]).index("vd")] == 24.0

"""Faults: a sweep killed with SIGKILL or interrupted with SIGINT (exit 130, the directory marked)
resumes byte-identically to an uninterrupted sweep; numerical faults are recorded per cell,
never turned into zeros; determinism, artifact by artifact.

The subprocesses run the ``rfggd`` executable with this checkout first on ``PYTHONPATH``, so
they run the code under test (the executable alone imports whatever checkout is installed)."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import parse_config
from rfggd_cli.grid import summary
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.rundir import is_complete, mark_interrupted
from rfggd_cli.scenarios.car import car_scenario
from rfggd_cli.sweep import run_sweep
from tests.paths import ROOT, checkout_env, interruptible

RFGGD = str(Path(sys.executable).with_name("rfggd"))
CHECKOUT = checkout_env()  # the environment of every subprocess: this checkout's rfggd_cli
# what a resumed sweep may do differently from an uninterrupted one
RUN_DEPENDENT = (
    "wall_seconds",
    "compute_seconds",
    "computed_chunks",
    "resumed_chunks",
    "provenance",
)  # (its start time and command line)

# six chunks of about 2 s each (online H = 5, 1000 steps): after the first chunk is on disk a
# signal has seconds to arrive before the sweep could finish, even on a loaded machine (at
# 0.5 s a chunk, a starved test process once found the sweep already done)
SLOW_SWEEP = {
    "scenario": "leader_follower",
    "dt": 0.01,
    "steps": 1000,
    "adaptation": {"method": "rfggd", "horizon": 5, "trust_radius": 0.05, "trust_radius_max": 1.0},
    "sweep": {"axes": {"alpha1": {"values": [0.1, 0.12, 0.14, 0.16, 0.18, 0.2]}}, "chunk_size": 1},
}


def write_config(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def start_sweep(cfg: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [RFGGD, "sweep", str(cfg), "--out", str(out), "--quiet", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=CHECKOUT,
        preexec_fn=interruptible,
    )


def rfggd(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([RFGGD, *args], capture_output=True, text=True, env=CHECKOUT)


def test_subprocesses_run_this_checkout() -> None:
    probe = subprocess.run(
        [sys.executable, "-c", "import rfggd_cli; print(rfggd_cli.__file__)"],
        capture_output=True, text=True, env=CHECKOUT, cwd="/",
    )  # fmt: skip
    assert Path(probe.stdout.strip()).resolve() == ROOT / "rfggd_cli" / "__init__.py"


@pytest.fixture(scope="module")
def reference_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """SLOW_SWEEP run once, uninterrupted."""
    base = tmp_path_factory.mktemp("reference")
    cfg = write_config(base, SLOW_SWEEP)
    ref = rfggd("sweep", str(cfg), "--out", str(base / "ref"), "--quiet")
    assert ref.returncode == 0, ref.stdout + ref.stderr
    return base / "ref"


def assert_same_sweep(out: Path, ref: Path) -> None:
    """Every artifact of ``out`` equals the uninterrupted sweep's, byte for byte (metrics.json
    up to RUN_DEPENDENT, the manifest up to its order)."""
    files = sorted(p.relative_to(ref) for p in ref.rglob("*") if p.is_file())
    assert sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()) == files
    for name in files:
        if name.name in ("metrics.json", ".rfggd-artifacts"):
            continue
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    manifest = sorted((out / ".rfggd-artifacts").read_text().splitlines())
    assert manifest == sorted((ref / ".rfggd-artifacts").read_text().splitlines())
    ours, theirs = (json.loads((d / "metrics.json").read_text()) for d in (out, ref))
    for key in RUN_DEPENDENT:
        ours.pop(key), theirs.pop(key)
    assert ours == theirs


def wait_for_chunks(out: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while len(list((out / "chunks").glob("chunk-*.csv"))) < n:
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < deadline
        time.sleep(0.05)


@pytest.mark.slow
def test_sigkill_then_resume_is_byte_identical(tmp_path, reference_sweep):
    cfg = write_config(tmp_path, SLOW_SWEEP)
    out = tmp_path / "killed"
    proc = start_sweep(cfg, out)
    wait_for_chunks(out, 2, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (out / "heatmap.csv").exists() and not (out / "metrics.json").exists()
    assert not is_complete(out)
    again = rfggd("sweep", str(cfg), "--out", str(out))
    assert again.returncode == 2 and "already holds a run" in again.stdout + again.stderr
    res = rfggd("sweep", str(cfg), "--out", str(out), "--resume", "--quiet")
    assert res.returncode == 0, res.stdout + res.stderr
    assert_same_sweep(out, reference_sweep)
    m = json.loads((out / "metrics.json").read_text())
    assert m["resumed_chunks"] >= 2 and m["computed_chunks"] + m["resumed_chunks"] == 6


@pytest.mark.slow
def test_sigint_then_resume_is_byte_identical(tmp_path, reference_sweep):
    cfg = write_config(tmp_path, SLOW_SWEEP)
    out = tmp_path / "int"
    proc = start_sweep(cfg, out)
    wait_for_chunks(out, 1, proc)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, output
    assert "Traceback" not in output and "interrupted" in output
    assert (out / "INTERRUPTED").exists() and not (out / "metrics.json").exists()
    assert not (out / "heatmap.csv").exists() and not is_complete(out)
    done = sorted(p.name for p in (out / "chunks").glob("chunk-*.csv"))
    kept = {name: (out / "chunks" / name).read_bytes() for name in done}
    res = rfggd("sweep", str(cfg), "--out", str(out), "--resume", "--quiet")
    assert res.returncode == 0, res.stdout + res.stderr
    assert is_complete(out) and not (out / "INTERRUPTED").exists()
    assert_same_sweep(out, reference_sweep)
    for name, data in kept.items():  # the chunks finished before the interrupt were kept
        assert (out / "chunks" / name).read_bytes() == data
    m = json.loads((out / "metrics.json").read_text())
    assert m["resumed_chunks"] == len(done) >= 1
    assert m["computed_chunks"] + m["resumed_chunks"] == 6


def test_resume_refuses_a_different_sweep(tmp_path):
    base = {
        "scenario": "car",
        "dt": 0.01,
        "steps": 150,
        "sweep": {"axes": {"a": {"values": [1.0, 2.0]}, "b": {"values": [1.0]}}},
    }
    run_sweep(parse_config(base), out_dir=tmp_path)
    other = {**base, "sweep": {"axes": {"a": {"values": [1.0, 3.0]}, "b": {"values": [1.0]}}}}
    with pytest.raises(Exception, match="different config"):
        run_sweep(parse_config(other), out_dir=tmp_path, resume=True)


def test_nan_state_is_a_recorded_failure_not_a_zero():
    sc = car_scenario()
    roll = rollout(sc, np.array([[3.0, 1.0], [3.0, 1.0]]), 20, x0=np.array([[0.5], [np.nan]]))
    assert roll.time_to_infeasibility.tolist() == [20, 0]
    tti, feasible, status = summary(roll, 1, False)
    assert (tti, feasible, status) == (0, False, "failed")
    assert QPStatus.label_of(3) == "failed"
    assert summary(roll, 0, False) == (20, True, "ok")


def test_same_config_gives_identical_artifacts(tmp_path):
    """Every artifact of a leader-follower run, byte for byte: both CSVs, config.yaml, the panels
    and the animation; metrics.json but for the wall time."""
    cfg = parse_config(
        {
            "scenario": "leader_follower",
            "dt": 0.01,
            "steps": 60,
            "adaptation": {"method": "rfggd", "horizon": 4, "trust_radius": 0.05},
        }
    )
    from rfggd_cli.experiment import run_experiment

    run_experiment(cfg, out_dir=tmp_path / "a")
    run_experiment(cfg, out_dir=tmp_path / "b")
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    assert set(names) >= {"config.yaml", "trajectory.csv", "trajectory_initial.csv",
                          "leader_follower.png", "follow.gif", "metrics.json"}  # fmt: skip
    for name in names:
        if name != "metrics.json":
            assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    a, b = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in "ab")
    a.pop("wall_seconds"), b.pop("wall_seconds")
    started = a.pop("provenance").pop("started"), b.pop("provenance").pop("started")
    assert all(re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", s) for s in started)
    assert a == b
    assert os.path.getsize(tmp_path / "a" / "trajectory.csv") > 1000
    assert a["constant_time_to_infeasibility"] == 60 and a["time_to_infeasibility"] == 60


def test_unreadable_sweep_chunks_are_recomputed_and_the_resume_is_byte_identical(tmp_path):
    """A sweep chunk file that does not parse as its chunk (cut in a row or at a row
    boundary, another header, garbage, empty) is computed again on --resume, one line each;
    the intact one is reused, and every artifact ends byte-identical to the uninterrupted
    sweep's. (Before, a cut chunk made the resumed sweep fail with IndexError, exit 1.)"""
    from typer.testing import CliRunner

    from rfggd_cli.cli import app
    from tests.test_uncertainty import corrupt

    data = {
        "scenario": "car", "dt": 0.01, "steps": 150,
        "sweep": {"axes": {"a": {"start": 0.5, "stop": 6.0, "num": 12},
                           "b": {"start": 0.5, "stop": 5.0, "num": 10}}, "chunk_size": 20},
    }  # fmt: skip
    cfg = write_config(tmp_path, data)
    ref, out = tmp_path / "ref", tmp_path / "out"
    runner = CliRunner()
    assert runner.invoke(app, ["sweep", str(cfg), "--out", str(ref), "-q"]).exit_code == 0
    shutil.copytree(ref, out)
    hows = ["cut in a row", "rows missing", "other columns", "garbage", "empty"]
    for i, how in enumerate(hows):
        corrupt(out / "chunks" / f"chunk-{i:05d}.csv", how)
    (out / "heatmap.csv").unlink()
    (out / "metrics.json").unlink()
    mark_interrupted(out, reason="killed")
    result = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--resume"])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[:5] == [
        "chunk 0: unreadable (cut short in a row), recomputed",
        "chunk 1: unreadable (19 rows, expected 20), recomputed",
        "chunk 2: unreadable (not this work's header), recomputed",
        "chunk 3: unreadable (not UTF-8 text at byte 0), recomputed",
        "chunk 4: unreadable (empty), recomputed",
    ]
    assert_same_sweep(out, ref)
    m = json.loads((out / "metrics.json").read_text())
    assert (m["computed_chunks"], m["resumed_chunks"]) == (5, 1)

"""Sweeps on a real Dask cluster (scheduler + workers on 127.0.0.1): same bytes as in-process,
and a worker killed mid-sweep costs time, not results."""

from __future__ import annotations

import os
import signal

import pytest

from rfggd_cli.config import parse_config
from rfggd_cli.sweep import run_sweep
from tests.cluster import dask_cluster

pytestmark = pytest.mark.slow


def car_sweep_config(n=12, chunk=8):
    return parse_config(
        {
            "scenario": "car",
            "dt": 0.01,
            "steps": 150,
            "car": {"x0": 0.5, "c": 0.3},
            "sweep": {
                "axes": {
                    "a": {"start": 0.1, "stop": 5.0, "num": n},
                    "car.x0": {"values": [0.1, 0.5, 0.9]},
                    "b": {"start": 0.1, "stop": 5.0, "num": n},
                },
                "chunk_size": chunk,
            },
        }
    )


def lf_sweep_config():
    return parse_config(
        {
            "scenario": "leader_follower",
            "dt": 0.01,
            "steps": 300,
            "adaptation": {
                "method": "rfggd",
                "horizon": 3,
                "trust_radius": 0.05,
                "trust_radius_max": 1.0,
            },
            "sweep": {
                "axes": {
                    "alpha1": {"values": [0.1, 0.15, 0.2, 0.3]},
                    "adaptation.horizon": {"values": [0, 3]},
                },
                "chunk_size": 1,
            },
        }
    )


def test_remote_cluster_matches_in_process_byte_for_byte(tmp_path):
    cfg = car_sweep_config()
    run_sweep(cfg, out_dir=tmp_path / "local")
    with dask_cluster(tmp_path) as (addr, _):
        run_sweep(cfg, out_dir=tmp_path / "remote", scheduler=addr)
    a = (tmp_path / "local" / "heatmap.csv").read_bytes()
    b = (tmp_path / "remote" / "heatmap.csv").read_bytes()
    assert a == b and a.count(b"\n") == 12 * 3 * 12 + 1


def test_local_cluster_workers_match_in_process(tmp_path):
    cfg = lf_sweep_config()
    run_sweep(cfg, out_dir=tmp_path / "inproc")
    run_sweep(cfg, out_dir=tmp_path / "local2", workers=2)
    a = (tmp_path / "inproc" / "heatmap.csv").read_bytes()
    assert a == (tmp_path / "local2" / "heatmap.csv").read_bytes()
    assert b"reward_sum" in a.splitlines()[0]


def test_killed_worker_mid_sweep_still_completes_identically(tmp_path):
    cfg = lf_sweep_config()
    run_sweep(cfg, out_dir=tmp_path / "ref")
    with dask_cluster(tmp_path) as (addr, workers):
        killed = []

        def kill_one(_chunk):
            if not killed:
                os.killpg(workers[0].pid, signal.SIGKILL)
                killed.append(workers[0].pid)

        res = run_sweep(cfg, out_dir=tmp_path / "killed", scheduler=addr, on_chunk=kill_one)
        assert killed and workers[0].wait(timeout=10) == -signal.SIGKILL
    assert res.metrics["computed_chunks"] == 8
    a = (tmp_path / "ref" / "heatmap.csv").read_bytes()
    assert a == (tmp_path / "killed" / "heatmap.csv").read_bytes()


def test_method_comparison_on_workers_and_a_scheduler_matches_in_process(tmp_path):
    """rfggd compare --methods runs each (method, seed) as a Dask task: the same compare.csv
    (wall seconds aside), best_so_far.csv and table as in-process, on local workers and on an
    existing scheduler."""
    from rfggd_cli.compare import run_compare
    from rfggd_cli.config import load_config
    from tests.figures import table
    from tests.paths import CONFIGS

    config = load_config(CONFIGS / "car.yaml")
    options = {"methods": ["constant", "random", "cmaes", "rfggd"], "budget": 25, "seeds": 3,
               "sensitivity_cost": 1.0}  # fmt: skip
    runs = {"inproc": {}, "workers": {"workers": 2}}
    with dask_cluster(tmp_path) as (addr, _):
        runs["scheduler"] = {"scheduler": addr}
        for name, where in runs.items():
            run_compare(config, out_dir=tmp_path / name, **options, **where)
    reference = table(tmp_path / "inproc" / "compare.csv")
    assert len(reference["method"]) == 1 + 3 + 3 + 1
    for name in ("workers", "scheduler"):
        other = table(tmp_path / name / "compare.csv")
        assert set(other) == set(reference)
        for column in reference:
            if column != "wall_seconds":
                assert other[column] == reference[column], (name, column)
        for artifact in ("best_so_far.csv",):
            assert (tmp_path / name / artifact).read_bytes() == (
                tmp_path / "inproc" / artifact
            ).read_bytes(), (name, artifact)

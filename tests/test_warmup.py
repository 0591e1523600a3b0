"""``python -m rfggd_cli.warmup`` (``make setup``): every numba kernel compiled and cached, the
SOCP interior point kernel too, so that a first conic run after it compiles nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from tests.paths import CONFIGS, ROOT, checkout_env


@pytest.mark.slow
def test_the_warm_up_leaves_nothing_for_a_first_conic_run_to_compile(tmp_path):
    cache = tmp_path / "numba"
    cache.mkdir()
    env = checkout_env(NUMBA_CACHE_DIR=str(cache), RFGGD_CACHE_DIR=str(tmp_path / "rfggd"))
    cold = [sys.executable, "-m", "rfggd_cli", "run", str(CONFIGS / "acc_robust.yaml"),
            "--set", "adaptation.method=none", "--set", "steps=50", "--set",
            "uncertainty.samples=2", "--out", str(tmp_path / "cold"), "-q"]  # fmt: skip
    res = subprocess.run(cold, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "note: compiling the SOCP kernel once" in res.stderr  # an empty cache compiles it
    shutil.rmtree(cache)  # empty again: the warm-up compiles everything
    cache.mkdir()
    res = subprocess.run([sys.executable, "-m", "rfggd_cli.warmup"], capture_output=True,
                         text=True, env=env, cwd=ROOT, timeout=600)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("numba kernels compiled and cached in ")
    warm = [*cold[:-3], "--out", str(tmp_path / "warm"), "-q"]
    res = subprocess.run(warm, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "note: compiling" not in res.stderr, res.stderr

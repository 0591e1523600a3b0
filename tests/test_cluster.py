"""The local Dask cluster (:mod:`rfggd_cli.cluster`): on Linux its workers are forked from this
process, so they start with its modules; a start method the user's Dask configuration names is
kept; a worker killed mid-run is replaced and every task still answers. Real LocalClusters,
real worker processes."""

from __future__ import annotations

import os
import signal
import sys
import types
from pathlib import Path

import dask
import pytest

from rfggd_cli.cluster import START_METHOD_KEY, local_start_method, run_tasks

MARKER = "rfggd_test_cluster_marker"  # a module that exists in this process only
ENV = "DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD"
linux = pytest.mark.skipif(sys.platform != "linux", reason="workers are forked on Linux only")


def worker_view(i: int) -> tuple[int, bool, int]:
    """(the task, whether the worker has this process's marker module, the worker's pid)."""
    return i, MARKER in sys.modules, os.getpid()


def killing_its_worker_once(i: int, flag: str) -> int:
    """i², after killing the worker that first runs task 0 (once: ``flag`` is created first)."""
    if i == 0 and not Path(flag).exists():
        Path(flag).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return i * i


def answers(fn, tasks, **kw) -> dict:
    found: dict = {}
    run_tasks(fn, tasks, found.__setitem__, **kw)
    return found


@pytest.fixture
def marker(monkeypatch):
    monkeypatch.setitem(sys.modules, MARKER, types.ModuleType(MARKER))


def test_the_start_method_is_fork_unless_the_dask_configuration_names_one(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    monkeypatch.delenv("NUMBA_THREADING_LAYER", raising=False)
    assert local_start_method() == ("fork" if sys.platform == "linux" else "spawn")
    for named in ("spawn", "forkserver"):  # even spawn, Dask's own default, once it is named
        monkeypatch.setenv(ENV, named)
        assert local_start_method() == named
    monkeypatch.delenv(ENV)
    with dask.config.set({START_METHOD_KEY: "forkserver"}):  # set by the calling program
        assert local_start_method() == "forkserver"
    monkeypatch.setenv("NUMBA_THREADING_LAYER", "omp")  # GNU OpenMP hangs in a forked child
    assert local_start_method() == "spawn"
    monkeypatch.setenv("NUMBA_THREADING_LAYER", "tbb")
    assert local_start_method() == ("fork" if sys.platform == "linux" else "spawn")


@linux
def test_forked_workers_start_with_this_processs_modules(marker, monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    monkeypatch.delenv("NUMBA_THREADING_LAYER", raising=False)
    found = answers(worker_view, {i: (i,) for i in range(4)}, workers=2)
    assert sorted(found) == [0, 1, 2, 3] and all(found[i][0] == i for i in found)
    assert all(has_marker for _, has_marker, _ in found.values())
    assert os.getpid() not in {pid for _, _, pid in found.values()}  # other processes
    assert dask.config.get(START_METHOD_KEY) == "spawn"  # the setting ends with the cluster


@pytest.mark.slow
def test_a_named_spawn_starts_fresh_workers(marker, monkeypatch):
    monkeypatch.setenv(ENV, "spawn")
    found = answers(worker_view, {0: (0,), 1: (1,)}, workers=2)
    assert sorted(found) == [0, 1]
    assert not any(has_marker for _, has_marker, _ in found.values())


@linux
@pytest.mark.slow
def test_a_worker_killed_mid_run_is_replaced_and_every_task_answers(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    flag = tmp_path / "killed"
    found = answers(killing_its_worker_once, {i: (i, str(flag)) for i in range(6)}, workers=2)
    assert flag.exists()  # a worker was killed
    assert found == {i: i * i for i in range(6)}

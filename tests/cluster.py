"""A real Dask cluster on 127.0.0.1 for the distributed tests: `dask scheduler` + `dask worker`s.

Ports are free ones picked by the OS; every process is killed at the end, whatever happens.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from tests.paths import checkout_env

DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _spawn(args: list[str], log: Path) -> subprocess.Popen:
    env = checkout_env(PYTHONUNBUFFERED="1")  # the workers run this checkout's code
    return subprocess.Popen(
        args, stdout=log.open("w"), stderr=subprocess.STDOUT, env=env, start_new_session=True
    )


@contextmanager
def dask_cluster(tmp: Path, n_workers: int = 2, timeout: float = 60.0):
    """Yield (address, worker processes); the workers are plain `dask worker` (no nanny), so
    killing one really loses it."""
    from dask.distributed import Client

    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [
        _spawn(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            tmp / "scheduler.log",
        )
    ]
    workers = []
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError((tmp / "scheduler.log").read_text()) from None
                time.sleep(0.1)
        for i in range(n_workers):
            w = _spawn(
                [
                    DASK,
                    "worker",
                    addr,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                    "--name",
                    f"w{i}",
                ],
                tmp / f"worker{i}.log",
            )
            workers.append(w)
            procs.append(w)
        with Client(addr, timeout="20s") as client:
            client.wait_for_workers(n_workers, timeout=timeout)
        yield addr, workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
        for p in procs:
            p.wait(timeout=10)

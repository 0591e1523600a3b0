"""What numba's compilation costs, per kernel and signature, with an empty cache.

    python -m bench.compile_costs          # the table of each warm-up part, then the totals
    python -m bench compile                # the totals only, as rows of the bench table

Each measurement runs in a fresh interpreter on an empty ``NUMBA_CACHE_DIR``. numba reports
every compilation as a ``numba:compile`` event (start, end); a kernel's *inclusive* time holds
the compilation of what it calls, its *exclusive* time does not (the relinking and optimising
of its callees' code, which numba repeats at every level, is its own). Times are CPU seconds of
the one compiling thread (``time.process_time``), so another process on the machine does not
enter them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_PROBE = """
import json, sys, time
import numba.core.event as ev
stack, rows = [], []
class Listener(ev.Listener):
    def on_start(self, event):
        stack.append([time.process_time(), 0.0])
    def on_end(self, event):
        start, inner = stack.pop()
        took = time.process_time() - start
        if stack:
            stack[-1][1] += took
        f = event.data["dispatcher"].py_func
        rows.append([f.__module__ + "." + f.__name__, str(event.data["args"]), took, took - inner])
ev.register("numba:compile", Listener())
from rfggd_cli.qp.warmup import warm_up
start = time.process_time()
warm_up(sys.argv[1])
print(json.dumps({"total": time.process_time() - start, "rows": rows}))
"""


def part_costs(part: str) -> dict:
    """{"total": CPU s, "rows": [[kernel, signature, inclusive s, exclusive s], ...]} of one
    part of :func:`rfggd_cli.qp.warmup.warm_up` compiled from an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _PROBE, part], capture_output=True,
                             text=True, env=env, cwd=ROOT, check=True)  # fmt: skip
    return json.loads(out.stdout)


def _wall(args: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(args, env=env, cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - start


def first_and_warm_run() -> tuple[float, float, float]:
    """(the warm-up's wall s, the first ``rfggd run configs/acc.yaml``'s wall s with an empty
    cache, the next one's), each from an empty cache of its own."""
    exe = str(Path(sys.executable).with_name("rfggd"))
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": f"{tmp}/a", "RFGGD_CACHE_DIR": f"{tmp}/a/rows"}
        warm_up = _wall([sys.executable, "-m", "rfggd_cli.warmup"], env)
        env = {**env, "NUMBA_CACHE_DIR": f"{tmp}/b", "RFGGD_CACHE_DIR": f"{tmp}/b/rows"}
        run = [exe, "run", "configs/acc.yaml", "--out", f"{tmp}/run", "--overwrite", "-q"]
        first = _wall(run, env)
        warm = min(_wall(run, env) for _ in range(2))
    return warm_up, first, warm


def bench_compile(rows: list) -> None:
    """The bench table's rows: the warm-up, and the first run against a warm one."""
    warm_up, first, warm = first_and_warm_run()
    rows.append(("python -m rfggd_cli.warmup, empty cache (wall)", warm_up, "<= 15 s", ""))
    rows.append(("rfggd run configs/acc.yaml, first with an empty cache", first,
                 f"<= 3x warm: {first / warm:.2f}x", f"warm {warm:.2f} s"))  # fmt: skip


def main() -> None:
    from rfggd_cli.qp.warmup import PARTS

    for part in PARTS:
        costs = part_costs(part)
        print(f"\n## part {part!r}: {costs['total']:.1f} s CPU\n")
        print("| kernel | signature | inclusive s | exclusive s |\n|---|---|---|---|")
        for name, sig, incl, excl in sorted(costs["rows"], key=lambda r: -r[2]):
            if incl >= 0.25 and name.startswith("rfggd_cli"):
                short = sig if len(sig) <= 60 else sig[:57] + "..."
                print(
                    f"| {name.removeprefix('rfggd_cli.')} | `{short}` | {incl:.2f} | {excl:.2f} |"
                )
    warm_up, first, warm = first_and_warm_run()
    print(f"\nwarm-up (both parts at once) {warm_up:.1f} s wall; rfggd run configs/acc.yaml: "
          f"first {first:.1f} s, warm {warm:.1f} s ({first / warm:.2f}x)")  # fmt: skip


if __name__ == "__main__":
    main()

"""``python -m bench step`` and ``python -m bench online_step``: one controller step of the ACC.

Rows of the ``step`` benchmark (issue 23; goal: the safety-filter step, rows + QP, ≤ 25 µs):

* the ACC safety filter (configs/acc_filter.yaml: min ((u − u_nom)/M)², the headway barrier,
  the force bounds, no CLF; the driver's u_nom a run-time signal given per call) and the ACC
  of configs/acc.yaml, one ``ctrl(t, x, signals)`` call each through
  :class:`rfggd_cli.Controller` (its fast path), against the generic path (``evaluate_policy``
  on a batch of one);
* the rows alone (the generated function) against ``step_data`` + ``q``;
* the QP alone (:class:`rfggd_cli.qp.single.SingleQP`) against ``solve_arrays`` and DAQP's
  ``daqp.solve`` of the same QP (pip ``daqp``; skipped when not installed), and cbfpy's jitted
  ACC safety filter (bench/cbfpy_acc.py) where cbfpy is installed, or in the interpreter
  ``RFGGD_BENCH_CBFPY_PYTHON`` names (cbfpy pulls jax, which rfggd's environment need not have);
* numba's compilation of the generated rows: a fresh process's first call with a cold cache
  directory, then with the same (warm) directory.

``online_step``: :class:`rfggd_cli.online_adapter.OnlineAdapter` on the ACC, horizon H = 20
(goal ≤ 20 ms, real time at Δt = 0.02 s), median step of a closed loop.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.timing import _interleaved_medians, _median_time

ROOT = Path(__file__).resolve().parents[1]
ACC = ROOT / "configs" / "acc.yaml"
FILTER = ROOT / "configs" / "acc_filter.yaml"  # the ACC safety filter, u_nom a signal
US = 1e6


def _controllers():
    """(label, fast controller, generic copy, x, signals, the whole state) of each case."""
    from rfggd_cli import Controller

    out = []
    cases = (
        ("ACC safety filter (acc_filter.yaml, u_nom per call)", FILTER, {"u_nom": 2000.0}),
        ("ACC (acc.yaml)", ACC, None),
    )
    for label, path, signals in cases:
        fast = Controller.from_config(path)
        slow = fast.with_params({})
        slow._fast = False  # the generic path
        x = np.array([22.0, 60.0])
        fast(0.0, x, signals)
        assert fast._fast, "no fast path"
        out.append((label, fast, slow, x, signals, fast._states(x, signals, batch=False)[0]))
    return out


def _daqp_time(P, q, G, h) -> float | None:
    try:
        import daqp
    except ImportError:
        return None
    lower = np.full(h.shape, -1e30)
    sense = np.zeros(h.shape, dtype=np.int32)
    _, _, flag, _ = daqp.solve(P, q, G, h, lower, sense)
    assert flag == 1, flag
    return _median_time(lambda: daqp.solve(P, q, G, h, lower, sense), 2000)


def _cbfpy_seconds() -> tuple[float, str] | None:
    """cbfpy's jitted ACC safety-filter step (bench/cbfpy_acc.py): in this process where
    cbfpy is installed, else with the interpreter $RFGGD_BENCH_CBFPY_PYTHON names; None
    without either."""
    try:
        import cbfpy  # noqa: F401
    except ImportError:
        python = os.environ.get("RFGGD_BENCH_CBFPY_PYTHON")
        if not python:
            return None
        out = subprocess.run([python, str(ROOT / "bench" / "cbfpy_acc.py")], capture_output=True,
                             text=True, check=True)  # fmt: skip
        return float(out.stdout.split()[0]), f"in {python}"
    from bench.cbfpy_acc import step_seconds

    return step_seconds()[0], "this process"


def bench_single_step(rows) -> None:
    for k, (label, fast, slow, x, signals, state) in enumerate(_controllers()):
        _one_controller(rows, label, (fast, slow), (x, signals, state), cbfpy=k == 0)
    cold, warm, kernel = _compile_seconds()
    rows.append(("numba compile of the generated ACC rows, cold cache (python -m bench step)",
                 cold, f"first ctrl call {cold:.2f} s", f"warm cache {warm * 1e3:.0f} ms; a fresh "
                 f"process loads numba and the QP kernel first: {kernel:.2f} s"))  # fmt: skip


def _one_controller(rows, label: str, ctrls, inputs, *, cbfpy: bool) -> None:
    """The four rows of one controller (module docstring): ``ctrls`` its fast and generic
    copies, ``inputs`` x, the signals and the whole state; ``cbfpy``: with cbfpy's step."""
    from rfggd_cli.qp.batch import solve_arrays

    fast, slow = ctrls
    x, signals, state = inputs
    ours, generic = _interleaved_medians(lambda: fast(0.0, x, signals),
                                         lambda: slow(0.0, x, signals),
                                         rounds=20, calls=(500, 50))  # fmt: skip
    other = _cbfpy_seconds() if cbfpy else None
    cbfpy_text = "" if other is None else (
        f"; cbfpy's jitted safety_filter {other[0] * US:.0f} us ({other[0] / ours:.1f}x, "
        f"{other[1]})")  # fmt: skip
    if cbfpy and other is None:
        cbfpy_text = "; cbfpy not installed (set RFGGD_BENCH_CBFPY_PYTHON to a Python that has it)"
    rows.append((f"{label}: ctrl(t, x), rows + QP + StepInfo (python -m bench step)", ours,
                 f"<= 25 us: {ours * US:.1f} us", f"generic path {generic * US:.0f} us "
                 f"({generic / ours:.0f}x){cbfpy_text}"))  # fmt: skip
    step, theta, ctrl = fast._fast, fast.theta, fast.scenario.controller
    t_rows, t_generic = _interleaved_medians(
        lambda: step.rows(0.0, state, theta),
        lambda: (ctrl.step_data(0.0, state[None], theta[None]), ctrl.q(0.0, state[None])),
        rounds=20, calls=(500, 50),
    )  # fmt: skip
    G, h, q, _, _ = (a.copy() for a in step.rows(0.0, state, theta))
    t_qp = _median_time(lambda: step.qp.solve(q, G, h), 5000)
    t_both = _median_time(lambda: step(0.0, state, theta), 5000)
    rows.append((f"{label}: rows + QP, the fast step alone (python -m bench step)", t_both,
                 f"<= 25 us: {t_both * US:.1f} us",
                 f"rows {t_rows * US:.1f} us + QP {t_qp * US:.1f} us"))  # fmt: skip
    rows.append((f"{label}: rows alone, generated (python -m bench step)", t_rows,
                 f"{t_rows * US:.2f} us", f"step_data + q {t_generic * US:.0f} us "
                 f"({t_generic / t_rows:.0f}x)"))  # fmt: skip
    P = fast._P
    t_arrays = _median_time(lambda: solve_arrays(P, q[None], G[None], h[None]), 2000)
    t_daqp = _daqp_time(P, q, G, h)
    daqp_text = "daqp not installed" if t_daqp is None else (
        f"DAQP daqp.solve {t_daqp * US:.1f} us ({t_daqp / t_qp:.1f}x)")  # fmt: skip
    rows.append((f"{label}: QP alone, SingleQP (python -m bench step)", t_qp,
                 f"{t_qp * US:.2f} us",
                 f"{daqp_text}; solve_arrays {t_arrays * US:.1f} us"))  # fmt: skip


FIRST_CALL = """
import time
import numpy as np
from rfggd_cli import Controller
from rfggd_cli.qp.single import solve_single
c = Controller.from_config({path!r})
start = time.perf_counter()
solve_single(np.eye(2), np.ones(2), np.eye(2), np.ones(2))  # numba and the QP kernel, loaded
t = time.perf_counter()
c(0.0, c.x0)
assert c._fast
print(time.perf_counter() - t, t - start)
"""


def _compile_seconds() -> tuple[float, float, float]:
    """A fresh process's first ACC call (numba and the QP kernel loaded before) with an empty
    cache directory, then with it filled; and what loading numba and the kernel took."""
    with tempfile.TemporaryDirectory() as folder:
        path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
        env = {**os.environ, "RFGGD_CACHE_DIR": folder, "PYTHONPATH": path}
        times = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", FIRST_CALL.format(path=str(ACC))],
                                 env=env, capture_output=True, text=True, check=True)  # fmt: skip
            times.append([float(v) for v in out.stdout.strip().splitlines()[-1].split()])
    return times[0][0], times[1][0], times[1][1]


def bench_online_step(rows, steps: int = 60, horizon: int = 20) -> None:
    from rfggd_cli import Controller
    from rfggd_cli.online_adapter import OnlineAdapter

    ctrl = Controller.from_config(ACC)
    adapter = OnlineAdapter(ctrl, horizon=horizon)
    x, t0, dt = ctrl.x0, ctrl.scenario.t0, ctrl.dt
    times = []
    for k in range(steps):
        t = t0 + k * dt
        start = time.perf_counter()
        u, _, info = adapter.step(t, x)
        times.append(time.perf_counter() - start)
        if not info.feasible:
            break
        x = ctrl.model_step(t, x, u)
    median = float(np.median(times[1:]))
    rows.append((f"online ACC step, H = {horizon} (python -m bench online_step)", median,
                 f"<= 20 ms: {median * 1e3:.1f} ms", f"median of {len(times) - 1} closed-loop "
                 f"steps, max {max(times[1:]) * 1e3:.1f} ms"))  # fmt: skip


__all__ = ["bench_online_step", "bench_single_step"]

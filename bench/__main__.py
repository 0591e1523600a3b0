"""``python -m bench``: every benchmark of DESIGN.md §7, printed as one table.

Each row times rfggd and a reference on the same problems in this process; ratios are
reference / rfggd. "projected" references are timed on a sample and scaled linearly (noted).
"""

from __future__ import annotations

import argparse
import ast
import statistics
import subprocess
import sys
import time
import warnings

import numpy as np

from bench.timing import _interleaved_medians, _median_time

warnings.filterwarnings("ignore")


def cbf_clf_qp(B: int, seed: int = 0):
    """Random CBF-CLF-QPs of the leader-follower shape: z = (v, ω, δ), 3 CBF rows + 1 CLF row."""
    rng = np.random.default_rng(seed)
    P = np.diag([2.0, 2.0, 200.0])
    G = rng.normal(size=(B, 4, 3))
    G[:, :3, 2] = 0.0
    G[:, 3, 2] = -1.0
    h = np.abs(rng.normal(size=(B, 4))) * 0.5 + 0.1
    h[:, 3] = rng.normal(size=B) * 0.5
    q = rng.normal(size=(B, 3)) * 0.5
    q[:, 2] = 0.0
    return P, q, G, h


def bench_single_qp(rows):
    import cvxpy as cp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.qp import solve_qp

    P, q, G, h = cbf_clf_qp(1)
    Pt = torch.tensor(P)
    args = [torch.tensor(a[0], requires_grad=True) for a in (q, G, h)]

    def ours():
        z = solve_qp(Pt, *args).z
        z.sum().backward()

    z = cp.Variable(3)
    qp, Gp, hp = cp.Parameter(3), cp.Parameter((4, 3)), cp.Parameter(4)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P) + qp @ z), [Gp @ z <= hp])
    layer = CvxpyLayer(prob, parameters=[qp, Gp, hp], variables=[z])

    def layers():
        (zz,) = layer(*args)
        zz.sum().backward()

    qp.value, Gp.value, hp.value = q[0], G[0], h[0]

    def plain():
        prob.solve(solver=cp.CLARABEL)

    t_ours, t_layer = _interleaved_medians(ours, layers, rounds=20, calls=(15, 10))
    t_plain = _median_time(plain, 200)
    rows.append(
        (
            "one CBF-CLF-QP fwd+bwd (median of 300, interleaved with cvxpylayers)",
            t_ours,
            f">= 30x cvxpylayers: {t_layer / t_ours:.0f}x",
            f"cvxpylayers {t_layer * 1e3:.2f} ms ({t_layer / t_ours:.0f}x); "
            f"cvxpy+Clarabel fwd only {t_plain * 1e3:.2f} ms ({t_plain / t_ours:.0f}x)",
        )
    )


def bench_batch_qp(rows, B=10_000):
    import cvxpy as cp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.qp import solve_qp

    P, q, G, h = cbf_clf_qp(B)
    Pt = torch.tensor(P)
    args = [torch.tensor(a, requires_grad=True) for a in (q, G, h)]

    def ours():
        z = solve_qp(Pt, *args).z
        z.sum().backward()

    t_ours = _median_time(ours, 7)
    n_ref = 300
    z = cp.Variable(3)
    qp, Gp, hp = cp.Parameter(3), cp.Parameter((4, 3)), cp.Parameter(4)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P) + qp @ z), [Gp @ z <= hp])
    layer = CvxpyLayer(prob, parameters=[qp, Gp, hp], variables=[z])
    sub = [a[:n_ref].detach().clone().requires_grad_(True) for a in args]

    def layers():
        (zz,) = layer(*sub)
        zz.sum().backward()

    t_layer = _median_time(layers, 3) * B / n_ref

    def plain():
        for b in range(n_ref):
            qp.value, Gp.value, hp.value = q[b], G[b], h[b]
            prob.solve(solver=cp.CLARABEL)

    t_plain = _median_time(plain, 1) * B / n_ref
    rows.append(
        (
            f"batch of {B:,} CBF-CLF-QPs fwd+bwd",
            t_ours,
            "<= 0.1 s",
            f"cvxpylayers {t_layer:.2f} s projected from {n_ref} ({t_layer / t_ours:.0f}x); "
            f"cvxpy+Clarabel fwd {t_plain:.2f} s projected ({t_plain / t_ours:.0f}x)",
        )
    )


def bench_car_heatmap(rows, n=100):
    import cvxpy as cp

    from rfggd_cli.config import parse_config
    from rfggd_cli.sweep import run_sweep

    cfg = parse_config(
        {
            "scenario": "car",
            "dt": 0.01,
            "steps": 150,
            "car": {"x0": 0.5, "c": 0.3},
            "sweep": {
                "axes": {
                    "a": {"start": 0.1, "stop": 5.0, "num": n},
                    "b": {"start": 0.1, "stop": 5.0, "num": n},
                }
            },
        }
    )
    run_sweep(
        parse_config(
            {
                **cfg.model_dump(exclude_none=True),
                "sweep": {"axes": {"a": {"values": [1.0]}, "b": {"values": [1.0]}}},
            }
        )
    )
    t_ours = _median_time(lambda: run_sweep(cfg), 3)
    # reference: each cell rolled out with the LP solved by cvxpy + Clarabel at every step
    u = cp.Variable(1)
    lo, hi = cp.Parameter(), cp.Parameter()
    prob = cp.Problem(cp.Maximize(u[0]), [u[0] >= lo, u[0] <= hi])
    rng = np.random.default_rng(0)
    cells = rng.uniform(0.1, 5.0, size=(10, 2))
    t = time.perf_counter()
    for a, b in cells:
        x = 0.5
        for k in range(150):
            tk = 0.01 * k
            lo.value, hi.value = 1 - a * (x - tk), 0.3 + b * (1 + 0.3 * tk - x)
            prob.solve(solver=cp.CLARABEL)
            if prob.status != cp.OPTIMAL:
                break
            x += 0.01 * float(u.value[0])
    t_ref = (time.perf_counter() - t) * n * n / len(cells)
    rows.append(
        (
            f"car heatmap {n}x{n} grid x 150 steps",
            t_ours,
            "<= 2 s, >= 1000x",
            f"cvxpy+Clarabel per cell {t_ref:.0f} s projected from {len(cells)} cells "
            f"({t_ref / t_ours:.0f}x)",
        )
    )


def _original_style_iteration(steps: int) -> float:
    """One iteration the way the original code does it: a CvxpyLayer built at every step,
    rollout through it, backward to θ. Returns seconds for ``steps`` steps."""
    import cvxpy as cp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    theta = torch.tensor([3.0, 1.0], requires_grad=True)
    x = torch.tensor(0.5, dtype=torch.float64)
    t0 = time.perf_counter()
    total = 0.0
    for k in range(steps):
        tk = 0.01 * k
        u = cp.Variable(1)
        lo, hi = cp.Parameter(), cp.Parameter()
        prob = cp.Problem(cp.Maximize(u[0]), [u[0] >= lo, u[0] <= hi])
        layer = CvxpyLayer(prob, parameters=[lo, hi], variables=[u])
        lo_t = 1 - theta[0] * (x - tk)
        hi_t = 0.3 + theta[1] * (1 + 0.3 * tk - x)
        (uu,) = layer(lo_t, hi_t)
        x = x + 0.01 * uu[0]
        total = total + x
    total.backward()
    return time.perf_counter() - t0


def bench_car_rfggd(rows):
    from rfggd_cli.adapt import RFGGD, AdaptSettings
    from rfggd_cli.adapt.assess import assess_and_differentiate, assess_theta
    from rfggd_cli.scenarios.car import car_scenario

    sc = car_scenario()
    theta = np.array([3.0, 1.0])
    opt = RFGGD(sc, 150, AdaptSettings())

    def one_iteration():
        a = assess_and_differentiate(sc, theta, 150)  # rollout + all gradients + diagnosis
        d = opt.direction(a, 5.0)  # LP
        assess_theta(sc, theta + d, 150)  # verification re-roll

    t_it = _median_time(one_iteration, 30)
    t_run = _median_time(lambda: RFGGD(sc, 150, AdaptSettings()).run(theta), 5)
    res = RFGGD(sc, 150, AdaptSettings()).run(theta)
    n_ref = 20
    t_ref = _original_style_iteration(n_ref) * 150 / n_ref
    rows.append(
        (
            "car RFGGD: one iteration (150 steps, median)",
            t_it,
            "<= 50 ms",
            f"original-style CvxpyLayer per step {t_ref:.2f} s projected from {n_ref} steps "
            f"({t_ref / t_it:.0f}x)",
        )
    )
    rows.append(
        (
            f"car RFGGD: whole run ({res.iterations} iterations, stop: {res.stop_reason}; "
            f"{res.initial_time_to_infeasibility} -> {res.final_time_to_infeasibility})",
            t_run,
            "<= 2 s (20 iterations)",
            f"original-style 20 iterations {20 * t_ref:.0f} s projected "
            f"({20 * t_ref / t_run:.0f}x)",
        )
    )


def _leader_follower_online(steps: int, horizon: int):
    from rfggd_cli.config import parse_config

    return parse_config(
        {
            "scenario": "leader_follower",
            "dt": 0.01,
            "steps": steps,
            "adaptation": {
                "method": "rfggd",
                "horizon": horizon,
                "trust_radius": 0.05,
                "trust_radius_max": 1.0,
                "trust_radius_min": 1e-3,
            },
        }
    )


def bench_leader_follower(rows, steps=1000, horizons=(30, 10)):
    """Online RFGGD on the leader-follower, 1000 steps of Δt = 0.01 s (10 s simulated), after a
    short warm-up run (numba's cached kernels load once per process). Real-time factor =
    simulated time / wall time (goals: ≥ 1 at H = 30, ≥ 3 at H = 10)."""
    import cvxpy as cp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.experiment import run_experiment

    run_experiment(_leader_follower_online(20, 5), companion=False)  # warm-up
    # reference step: a CvxpyLayer of the follower's QP built and solved with backward, as the
    # original code does at every look-ahead step; a run needs (2H + 1) such steps per control step
    P = np.diag([2.0, 2.0, 200.0])
    _, _q, G, h = cbf_clf_qp(1)
    n_ref = 20
    t0 = time.perf_counter()
    for _ in range(n_ref):
        z = cp.Variable(3)
        Gp, hp = cp.Parameter((4, 3)), cp.Parameter(4)
        prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P)), [Gp @ z <= hp])
        layer = CvxpyLayer(prob, parameters=[Gp, hp], variables=[z])
        Gt = torch.tensor(G[0], requires_grad=True)
        (zz,) = layer(Gt, torch.tensor(h[0]))
        zz.sum().backward()
    per_step = (time.perf_counter() - t0) / n_ref
    for horizon in horizons:
        cfg = _leader_follower_online(steps, horizon)
        t = time.perf_counter()
        res = run_experiment(cfg, companion=False)
        t_ours = time.perf_counter() - t
        t_ref = per_step * steps * (2 * horizon + 1)
        m = res.metrics
        factor = steps * cfg.dt / t_ours
        rows.append(
            (
                f"leader-follower {steps} steps, H = {horizon} online "
                f"(feasible {m['time_to_infeasibility']}/{steps}, reward mean "
                f"{m['reward_mean']:.4f}, {m['reused_lookaheads']} look-aheads reused)",
                t_ours,
                f">= {1 if horizon >= 30 else 3}x real time: {factor:.2f}x",
                f"cvxpylayers step {per_step * 1e3:.1f} ms -> {t_ref:.0f} s projected "
                f"({t_ref / t_ours:.0f}x)",
            )
        )


def _subprocess_seconds(args: list[str], repeats: int, cwd: str) -> float:
    """Median wall time of a fresh process (what a user waits for)."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(args, cwd=cwd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def bench_cli(rows):
    """Whole processes: ``rfggd --help`` and ``rfggd run configs/car.yaml`` (imports, the run,
    CSVs and figures), against the bare interpreter's start-up."""
    import tempfile
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("rfggd"))
    root = str(Path(__file__).resolve().parents[1])
    bare = _subprocess_seconds([sys.executable, "-c", "pass"], 5, root)
    torch_import = _subprocess_seconds([sys.executable, "-c", "import torch"], 3, root)
    t_help = _subprocess_seconds([exe, "--help"], 5, root)
    rows.append(
        (
            "rfggd --help, whole process (median of 5)",
            t_help,
            "<= 0.3 s",
            f"python -c pass {bare * 1e3:.0f} ms ({t_help / bare:.1f}x); "
            f"python -c 'import torch' alone {torch_import:.2f} s",
        )
    )
    with tempfile.TemporaryDirectory() as tmp:
        args = [exe, "run", "configs/car.yaml", "--out", f"{tmp}/run", "--overwrite", "-q"]
        t_run = _subprocess_seconds(args, 5, root)
        heavy = _imported_by(args[1:], ("torch", "numba", "cvxpy", "distributed"), root)
    rows.append(
        (
            "rfggd run configs/car.yaml, whole process (median of 5)",
            t_run,
            "<= 1.5 s",
            f"python -c pass {bare * 1e3:.0f} ms; python -c 'import torch' alone "
            f"{torch_import:.2f} s; the run imported "
            f"{'(the probe run failed)' if heavy is None else ', '.join(heavy) or 'none'} of "
            "torch, numba, cvxpy, distributed",
        )
    )


def _imported_by(args: list[str], modules: tuple[str, ...], cwd: str) -> list[str] | None:
    """Which of ``modules`` the command ``rfggd *args`` has imported when it exits (None when
    the command failed)."""
    code = (
        "import atexit, sys\n"
        f"atexit.register(lambda: print('\\nIMPORTED', [m for m in {modules!r} "
        "if m in sys.modules]))\n"
        f"sys.argv = ['rfggd', *{args!r}]\n"
        "from rfggd_cli.cli import main\n"
        "main()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True)
    lines = [line for line in out.stdout.splitlines() if line.startswith("IMPORTED ")]
    if out.returncode != 0 or not lines:
        return None
    return ast.literal_eval(lines[-1].removeprefix("IMPORTED "))


def bench_sweep_command(rows, n=100):
    """``rfggd sweep`` of the car, n x n x 150 steps: the cell computation the command reports
    in metrics.json (compute_seconds, a fresh process: numba's kernels load on the first chunk)
    against run_sweep of the same grid in this process (warm, no directory)."""
    import json
    import tempfile
    from pathlib import Path

    from rfggd_cli.config import load_config
    from rfggd_cli.sweep import run_sweep

    root = Path(__file__).resolve().parents[1]
    axes = [f"sweep.axes.a.num={n}", f"sweep.axes.b.num={n}"]
    cfg = load_config(root / "configs" / "car.yaml", axes)
    t_in = _median_time(lambda: run_sweep(cfg), 3)
    path = "the kernel" if "rfggd_cli.qp._kernels" in sys.modules else "the closed form"
    exe = str(Path(sys.executable).with_name("rfggd"))
    computes, walls = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(3):
            args = [exe, "sweep", "configs/car.yaml", "--set", axes[0], "--set", axes[1],
                    "--out", f"{tmp}/sweep", "--overwrite", "-q"]  # fmt: skip
            whole = _subprocess_seconds(args, 1, str(root))
            m = json.loads(Path(tmp, "sweep", "metrics.json").read_text())
            computes.append(m["compute_seconds"])
            walls.append((m["wall_seconds"], whole))
        numba = _imported_by(args[1:], ("numba",), str(root))
    t_cmd = statistics.median(computes)
    wall, whole = sorted(walls)[1]
    load = statistics.median(_first_kernel_call_seconds(str(root)) for _ in range(3))
    rows.append(
        (
            f"rfggd sweep car {n}x{n}x150: compute in metrics.json (median of 3)",
            t_cmd,
            f"<= 1.3x in-process: {t_cmd / t_in:.2f}x",
            f"run_sweep in this process {t_in:.3f} s (QPs by {path}); the command's "
            f"wall_seconds {wall:.2f} s (CSVs, heatmap.png), whole process {whole:.2f} s; "
            f"numba's first compiled call in a fresh process {load:.2f} s (the command "
            f"{_numba_text(numba)})",
        )
    )


def _numba_text(numba: list[str] | None) -> str:
    if numba is None:
        return "the probe run failed"
    return "imported numba" if numba else "solved its QPs without numba"


FIRST_CALL = """
import time
import numpy as np
from rfggd_cli.qp import _kernels
B, n, p = 300, 1, 2
data = (np.ones((B, n, n)), np.ones((B, n)), np.ones((B, p, n)), np.ones((B, p)),
        np.ones((B, 0, n)), np.zeros((B, 0)))
t = time.perf_counter()
_kernels.solve_batch(*data)
first = time.perf_counter() - t
t = time.perf_counter()
_kernels.solve_batch(*data)
print(first - (time.perf_counter() - t))
"""


def _first_kernel_call_seconds(cwd: str) -> float:
    """What the first call of the batched QP kernel costs in a fresh process beyond a warm call
    (numba initialises its CPU target and loads the cached machine code)."""
    import subprocess

    res = subprocess.run([sys.executable, "-c", FIRST_CALL], cwd=cwd, check=True,
                         capture_output=True, text=True)  # fmt: skip
    return float(res.stdout.strip())


def bench_cluster(rows, cells=(200, 400, 2000)):
    """The local Dask cluster: start-up (LocalCluster of 2 worker processes, forked on Linux, and
    a Client, until both workers ran a task that imports the sweep module), and a
    leader-follower 4-D grid of 1000 steps per cell in-process against ``--workers 2``
    (run_sweep both ways, this process; the cluster time includes its start-up and shutdown).
    The grids have the default chunk size: in-process, each is one batch whose QPs are solved
    on both cores; on the cluster, its chunk is split over the two workers."""
    from rfggd_cli.cluster import run_tasks
    from rfggd_cli.config import parse_config
    from rfggd_cli.sweep import run_sweep

    t = time.perf_counter()
    run_tasks(_import_sweep, {0: (), 1: ()}, lambda key, value: None, workers=2)
    t_start = time.perf_counter() - t
    rows.append(
        (
            "local cluster, 2 workers: start, first tasks, shutdown",
            t_start,
            "<= 1.5 s",
            "(run_tasks of two tasks importing rfggd_cli.sweep)",
        )
    )
    for n in cells:
        k_values = np.linspace(0.0, 1.0, 10 if n >= 1000 else 4).tolist()
        a3 = np.geomspace(0.05, 2.0, n // (len(k_values) * 10)).tolist()
        data = {
            "scenario": "leader_follower",
            "dt": 0.01,
            "steps": 1000,
            "sweep": {
                "axes": {
                    "k": {"values": k_values},
                    "alpha1": {"values": np.geomspace(0.05, 2.0, 5).tolist()},
                    "alpha2": {"values": [0.1, 0.15]},
                    "alpha3": {"values": a3},
                },  # the default chunk_size (2500): one chunk, split over the workers
            },
        }
        cfg = parse_config(data)
        total = cfg.sweep.n_cells()
        t = time.perf_counter()
        a = run_sweep(cfg)
        t_in = time.perf_counter() - t
        t = time.perf_counter()
        b = run_sweep(cfg, workers=2)
        t_dask = time.perf_counter() - t
        assert a.rows == b.rows  # the same heatmap either way
        rows.append(
            (
                f"leader-follower sweep {total} cells x 1000 steps, --workers 2",
                t_dask,
                f"beats in-process: {t_in / t_dask:.2f}x",
                f"in-process {t_in:.2f} s",
            )
        )


def _import_sweep() -> int:
    import rfggd_cli.sweep  # noqa: F401

    return 0


def bench_expression_systems(rows):
    """Rollouts of the expression-defined car and leader-follower (their rows compiled,
    rfggd_cli.control.batch_rows) against the hand-written scenarios, the same batch in the same
    process: within 2x of the car's generic code, within 1.2x of the hand-written
    leader-follower's compiled rows (_leader_follower_kernel)."""
    import dataclasses
    from pathlib import Path

    from rfggd_cli.closed_loop import rollout
    from rfggd_cli.config import load_config
    from rfggd_cli.scenarios import build_scenario

    configs = Path(__file__).resolve().parents[1] / "configs"
    cases = [
        ("car", "car.yaml", "car_system.yaml", 2500, 150),
        ("leader-follower", "leader_follower.yaml", "leader_follower_system.yaml", 1, 1000),
        ("leader-follower", "leader_follower.yaml", "leader_follower_system.yaml", 100, 1000),
    ]
    for label, builtin, written, batch, steps in cases:
        b = build_scenario(load_config(configs / builtin))
        w = build_scenario(load_config(configs / written))
        rng = np.random.default_rng(0)
        thetas_b = b.theta0 * rng.uniform(0.5, 1.5, size=(batch, b.theta0.size))
        order = [list(b.param_names).index(n) for n in w.param_names]
        thetas_w = thetas_b[:, order]
        plain = dataclasses.replace(b, controller=dataclasses.replace(b.controller, compiled=None))
        t_b = _median_time(lambda b=plain, th=thetas_b, n=steps: rollout(b, th, n, record=False), 5)
        t_w = _median_time(lambda w=w, th=thetas_w, n=steps: rollout(w, th, n, record=False), 5)
        target = f"<= 2x hand-written: {t_w / t_b:.2f}x"
        compiled = ""
        if b.controller.compiled is not None:  # both compiled: the goal is 1.2x
            t_c = _median_time(lambda b=b, th=thetas_b, n=steps: rollout(b, th, n, record=False), 5)
            compiled = f"; its compiled rows {t_c * 1e3:.1f} ms"
            target = f"<= 1.2x hand-written compiled: {t_w / t_c:.2f}x"
        rows.append(
            (
                f"{label} as expressions (compiled rows): rollout of {batch} x {steps} steps",
                t_w,
                target,
                f"hand-written scenario, generic code {t_b * 1e3:.1f} ms{compiled}",
            )
        )


from bench.compile_costs import bench_compile  # noqa: E402
from bench.online import bench_online  # noqa: E402
from bench.qp_parity import bench_qp150, bench_qp_eq  # noqa: E402
from bench.single_step import bench_online_step, bench_single_step  # noqa: E402
from bench.socp import bench_socp  # noqa: E402

BENCHES = {
    "qp": bench_single_qp,
    "batch": bench_batch_qp,
    "qp_eq": bench_qp_eq,
    "qp150": bench_qp150,
    "heatmap": bench_car_heatmap,
    "rfggd": bench_car_rfggd,
    "leader_follower": bench_leader_follower,
    "expressions": bench_expression_systems,
    "cli": bench_cli,
    "sweep_command": bench_sweep_command,
    "cluster": bench_cluster,
    "step": bench_single_step,
    "online_step": bench_online_step,
    "online": bench_online,
    "compile": bench_compile,
    "socp": bench_socp,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    parser.add_argument("only", nargs="*", choices=[*BENCHES, []], help="benchmarks to run")
    args = parser.parse_args(argv)
    rows: list[tuple] = []
    for name in args.only or BENCHES:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        BENCHES[name](rows)
    width = max(len(r[0]) for r in rows)
    head = f"{'benchmark':<{width}}  {'rfggd':>10}  {'target (measured)':<30}"
    print(f"{head}  reference (same process)")
    for name, t, target, ref in rows:
        shown = f"{t * 1e3:.3f} ms" if t < 1 else f"{t:.3f} s"
        print(f"{name:<{width}}  {shown:>10}  {target:<30}  {ref}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

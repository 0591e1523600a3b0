"""``python -m bench socp``: one SOCP controller step, forward and backward (issue 27).

The problem is a CBF controller with a norm bound on its input: z = (a_x, a_y, δ),
min ½‖a − a_nom‖² + 50 δ² s.t. two barrier rows G z ≤ h and ‖(a_x, a_y)‖₂ ≤ a_max (active).
rfggd: :func:`rfggd_cli.socp.batch.solve_socp_batch` on a batch of one (the compiled interior
point method, its answer checked) and one :func:`rfggd_cli.socp.socp_vjp` (∂(wᵀz)/∂ of every
row); references in the same process: cvxpylayers (diffcp with Clarabel inside, forward +
backward through torch), Clarabel alone (the same standard form, forward only, nothing checked
or differentiated) and rfggd's Clarabel path (:func:`rfggd_cli.socp.solve_socp`: Clarabel, Newton
polish, the check) with the same vjp. A second row solves 1000 such problems (random a_nom) in
one batch, against the Clarabel path per problem.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.timing import _median_time


def _problem():
    from rfggd_cli.socp import NormCone

    P = np.diag([1.0, 1.0, 100.0])
    a_nom = np.array([3.0, -1.0])
    q = np.concatenate([-a_nom, [0.0]])
    G = np.array([[1.0, 0.5, -1.0], [-0.3, 1.0, 0.0]])
    h = np.array([0.8, 1.5])
    F = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    cone = NormCone(F, np.zeros(2), np.zeros(3), 1.0)
    return P, q, G, h, cone


def bench_socp(rows: list[tuple]) -> None:
    import clarabel
    import cvxpy as cp
    import scipy.sparse as sp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.qp.reference import clarabel_settings
    from rfggd_cli.socp import socp_from_rows, socp_vjp, solve_socp
    from rfggd_cli.socp.batch import solve_socp_batch

    P, q, G, h, cone = _problem()
    w = np.array([1.0, -0.5, 0.2])

    def ours():
        prob = socp_from_rows(P, q, G, h, [cone])
        out = solve_socp_batch(prob.P, prob.q[None], prob.A[None], prob.b[None], prob.dims)
        return socp_vjp(prob, out.one(0), w)

    def clarabel_path():
        prob = socp_from_rows(P, q, G, h, [cone])
        return socp_vjp(prob, solve_socp(prob), w)

    prob = socp_from_rows(P, q, G, h, [cone])

    def clarabel_alone():
        Ps = sp.csc_matrix(np.triu(P))
        s = clarabel.DefaultSolver(Ps, prob.q.copy(), sp.csc_matrix(prob.A), prob.b.copy(),
                                   prob.dims.clarabel(), clarabel_settings())  # fmt: skip
        return s.solve()

    z = cp.Variable(3)
    qp, Gp, hp, Fp, dp = (
        cp.Parameter(3),
        cp.Parameter((2, 3)),
        cp.Parameter(2),
        cp.Parameter((2, 3)),
        cp.Parameter(),
    )
    objective = cp.Minimize(0.5 * cp.sum_squares(np.sqrt(np.diag(P)) * z) + qp @ z)
    cons = [Gp @ z <= hp, cp.norm(Fp @ z) <= dp]
    layer = CvxpyLayer(cp.Problem(objective, cons), parameters=[qp, Gp, hp, Fp, dp], variables=[z])
    args = [
        torch.tensor(v, dtype=torch.float64, requires_grad=True) for v in (q, G, h, cone.F, cone.d)
    ]
    wt = torch.tensor(w)

    def reference():
        (zr,) = layer(*args, solver_args={"solve_method": "Clarabel"})
        return torch.autograd.grad((wt * zr).sum(), args)

    t_ours = _median_time(ours, 300)
    t_path = _median_time(clarabel_path, 100)
    t_clarabel = _median_time(clarabel_alone, 100)
    t_layers = _median_time(reference, 30)
    rows.append((
        "one SOCP step (2 rows + a norm-bounded input), solve + vjp",
        t_ours,
        f">= 10x cvxpylayers: {t_layers / t_ours:.1f}x",
        f"cvxpylayers {t_layers * 1e3:.2f} ms; Clarabel alone (forward only) "
        f"{t_clarabel * 1e3:.3f} ms ({t_clarabel / t_ours:.1f}x); rfggd's Clarabel path + vjp "
        f"{t_path * 1e3:.3f} ms",
    ))  # fmt: skip
    _batch_row(rows, prob, solve_socp_batch, solve_socp)
    _sweep_rows(rows)


SWEEP = "sweep.axes={p1: {start: 0.1, stop: 10.0, num: 12, scale: log}, " \
        "p2: {start: 0.1, stop: 10.0, num: 12, scale: log}}"  # fmt: skip


def _sweep_rows(rows) -> None:
    """A conic sweep's time per cell against the QP sweep's: the same 12 × 12 (p1, p2) grid of
    500-step rollouts (k = 1), the double integrator past two obstacles with ‖a‖ ≤ 1 (an SOCP
    per step, configs/double_integrator_disc.yaml) against the one-obstacle box version (a QP,
    configs/double_integrator.yaml) and against the disc config with its box instead of the
    disc (a QP with the same two obstacles); cells evaluated in this process."""
    from rfggd_cli.config import load_config
    from rfggd_cli.grid import evaluate_cells

    root = Path(__file__).resolve().parents[1] / "configs"
    box = ["controller.input_norm_bounds=null",
           "controller.input_bounds={ax: [-1.0, 1.0], ay: [-1.0, 1.0]}"]  # fmt: skip
    cases = [("double_integrator_disc.yaml", []), ("double_integrator_disc.yaml", box),
             ("double_integrator.yaml", [])]  # fmt: skip
    times = []
    for name, sets in cases:
        cfg = load_config(root / name, [SWEEP, "controller.params.k=1", *sets])
        cells = range(cfg.sweep.n_cells())
        evaluate_cells(cfg, range(2))  # compiled kernels and the system once, outside the time
        times.append(_median_time(lambda cfg=cfg, cells=cells: evaluate_cells(cfg, cells), 3)
                     / len(cells))  # fmt: skip
    rows.append((
        "SOCP sweep, 144 cells x 500 steps, two obstacles + disc, per cell",
        times[0],
        "",
        f"QP sweep, the same with a box: {times[1] * 1e3:.2f} ms per cell "
        f"({times[0] / times[1]:.1f}x); one obstacle + box {times[2] * 1e3:.2f} ms "
        f"({times[0] / times[2]:.1f}x)",
    ))  # fmt: skip


def _batch_row(rows, prob, solve_socp_batch, solve_socp) -> None:
    import dataclasses

    B = 1000
    rng = np.random.default_rng(0)
    qs = np.repeat(prob.q[None], B, 0)
    qs[:, :2] += rng.normal(size=(B, 2)) * 2.0
    As, bs = np.repeat(prob.A[None], B, 0), np.repeat(prob.b[None], B, 0)
    t_batch = _median_time(lambda: solve_socp_batch(prob.P, qs, As, bs, prob.dims), 5)
    out = solve_socp_batch(prob.P, qs, As, bs, prob.dims)
    sample = 50
    t_one = _median_time(lambda: [solve_socp(dataclasses.replace(prob, q=qs[i]))
                                  for i in range(sample)], 3) / sample  # fmt: skip
    rows.append((
        f"{B} SOCP steps in one batch ({int((out.path == 0).sum())} by the compiled path)",
        t_batch,
        "",
        f"rfggd's Clarabel path per problem {t_one * B * 1e3:.1f} ms projected from {sample} "
        f"({t_one * B / t_batch:.0f}x)",
    ))  # fmt: skip

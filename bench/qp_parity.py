"""Benchmarks of the QP layer against its peers, side by side in one process (issue #10).

* ``qp_eq``: batches of 1, 100 and 10 000 CBF-CLF-QPs *with an equality row*, forward +
  backward (gradients w.r.t. q, G, h, A, b), against cvxpylayers (diffcp) and qpth (if it is
  installed; otherwise the row says so). References that would take minutes are timed on a
  sample and scaled linearly ("projected").
* ``qp150``: one dense 150-variable QP (300 inequalities, 10 equalities), forward only, against
  Clarabel called directly on the same data (default settings, and the tightened settings of
  rfggd's own Clarabel backend); the solve is compared for agreement as well as time.
"""

from __future__ import annotations

import numpy as np

from bench.timing import _median_time as _median


def cbf_clf_qp_eq(B: int, seed: int = 0):
    """Leader-follower-shaped CBF-CLF-QPs z = (v, ω, δ) — 3 CBF rows, 1 CLF row with slack — and
    one equality row a_v v + a_ω ω = β (a HOCBF-like coupling of the inputs); all feasible."""
    rng = np.random.default_rng(seed)
    P = np.diag([2.0, 2.0, 200.0])
    G = rng.normal(size=(B, 4, 3))
    G[:, :3, 2] = 0.0
    G[:, 3, 2] = -1.0
    h = np.abs(rng.normal(size=(B, 4))) * 0.5 + 0.1
    h[:, 3] = rng.normal(size=B) * 0.5
    q = rng.normal(size=(B, 3)) * 0.5
    q[:, 2] = 0.0
    A = np.zeros((B, 1, 3))
    A[:, 0, :2] = rng.normal(size=(B, 2))
    # feasible by construction: the equality passes through a point z0 that satisfies the
    # inequalities (small inputs keep the CBF rows, a large enough slack the CLF row)
    z0 = np.zeros((B, 3))
    z0[:, :2] = rng.uniform(-0.02, 0.02, size=(B, 2))
    z0[:, 2] = np.maximum(0.0, np.einsum("bj,bj->b", G[:, 3, :2], z0[:, :2]) - h[:, 3]) + 1.0
    b = np.einsum("bij,bj->bi", A, z0)
    return P, q, G, h, A, b


def _qpth():
    try:
        from qpth.qp import QPFunction
    except ImportError:
        return None
    return QPFunction


def bench_qp_eq(rows):
    import cvxpy as cp
    import torch
    from cvxpylayers.torch import CvxpyLayer

    from rfggd_cli.qp import solve_qp

    QPFunction = _qpth()
    z = cp.Variable(3)
    P = np.diag([2.0, 2.0, 200.0])
    qp, Gp, hp = cp.Parameter(3), cp.Parameter((4, 3)), cp.Parameter(4)
    Ap, bp = cp.Parameter((1, 3)), cp.Parameter(1)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P) + qp @ z), [Gp @ z <= hp, Ap @ z == bp])
    layer = CvxpyLayer(prob, parameters=[qp, Gp, hp, Ap, bp], variables=[z])
    for B in (1, 100, 10_000):
        _, q, G, h, A, b = cbf_clf_qp_eq(B)
        Pt = torch.tensor(P)
        if B == 1:
            args = [torch.tensor(a[0], requires_grad=True) for a in (q, G, h, A, b)]
        else:
            args = [torch.tensor(a, requires_grad=True) for a in (q, G, h, A, b)]

        def ours(args=args, Pt=Pt):
            solve_qp(Pt, *args).z.sum().backward()

        t_ours = _median(ours, 300 if B == 1 else (30 if B == 100 else 5))
        sol = solve_qp(Pt, *args)
        n_ref = min(B, 300)
        sub = [a[:n_ref].detach().clone().requires_grad_(True) for a in args] if B > 1 else args

        def layers(sub=sub):
            (zz,) = layer(*sub)
            zz.sum().backward()

        t_layer = _median(layers, 100 if B == 1 else 3) * B / n_ref
        (z_layer,) = layer(*sub)
        agree = np.abs(
            z_layer.detach().numpy() - sol.z.detach().numpy()[: n_ref if B > 1 else None]
        ).max()
        ref = (
            f"cvxpylayers {_fmt(t_layer)}{' projected from 300' if B > n_ref else ''} "
            f"({t_layer / t_ours:.0f}x, max |dz| {agree:.0e})"
        )
        if QPFunction is None:
            ref += "; qpth not installed"
        else:
            Qb = Pt.expand(n_ref, 3, 3)
            qsub = [a[:n_ref].detach().clone().requires_grad_(True) for a in args]
            if B == 1:
                qsub = [a.detach().clone().unsqueeze(0).requires_grad_(True) for a in args]

            def qpth(qsub=qsub, Qb=Qb):
                zz = QPFunction(verbose=-1, check_Q_spd=False)(Qb, *qsub)
                zz.sum().backward()

            n_qpth = n_ref if B > 1 else 1
            t_qpth = _median(qpth, 100 if B == 1 else 3) * B / n_qpth
            z_qpth = QPFunction(verbose=-1, check_Q_spd=False)(Qb, *qsub).detach().numpy()
            agree = np.abs(z_qpth - sol.z.detach().numpy().reshape(-1, 3)[:n_qpth]).max()
            ref += (
                f"; qpth {_fmt(t_qpth)}{' projected from 300' if B > n_qpth else ''} "
                f"({t_qpth / t_ours:.0f}x, max |dz| {agree:.0e})"
            )
        target = "<= 0.3 ms" if B == 1 else ("<= 5 ms" if B == 100 else "<= 0.1 s")
        rows.append((f"{B:,} CBF-CLF-QP(s) with an equality, fwd+bwd", t_ours, target, ref))


def _fmt(t: float) -> str:
    return f"{t * 1e3:.2f} ms" if t < 1 else f"{t:.2f} s"


def dense_qp(n: int = 150, p: int = 300, m: int = 10, seed: int = 0):
    """A dense feasible QP: P = MᵀM/n + 1e-3 I, random G, A, a planted feasible point."""
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    P = M.T @ M / n + 1e-3 * np.eye(n)
    x = rng.normal(size=n)
    G = rng.normal(size=(p, n))
    h = G @ x + np.abs(rng.normal(size=p)) * (rng.random(p) < 0.5)
    A = rng.normal(size=(m, n))
    b = A @ x
    q = rng.normal(size=n)
    return P, q, G, h, A, b


def bench_qp150(rows):
    import clarabel
    import scipy.sparse as sp

    from rfggd_cli.qp.batch import solve_arrays
    from rfggd_cli.qp.reference import clarabel_settings as _settings

    P, q, G, h, A, b = dense_qp()

    def ours():
        return solve_arrays(P, q[None], G, h[None], A=A, b=b)

    def direct(settings):
        def run():
            M = sp.csc_matrix(np.vstack([A, G]))
            cones = [clarabel.ZeroConeT(A.shape[0]), clarabel.NonnegativeConeT(G.shape[0])]
            s = clarabel.DefaultSolver(
                sp.csc_matrix(np.triu(P)), q, M, np.concatenate([b, h]), cones, settings
            )
            return s.solve()

        return run

    default = clarabel.DefaultSettings()
    default.verbose = False
    t_ours = _median(ours, 7)
    sol = ours()
    t_def = _median(direct(default), 5)
    t_tight = _median(direct(_settings()), 5)
    x = np.asarray(direct(default)().x)
    rows.append(
        (
            f"150-variable dense QP (300 rows + 10 equalities), backend {sol.backend[0]}",
            t_ours,
            "<= 3x Clarabel",
            f"Clarabel direct {_fmt(t_def)} ({t_def / t_ours:.1f}x), with rfggd's tight "
            f"tolerances {_fmt(t_tight)} ({t_tight / t_ours:.1f}x); max |dz| "
            f"{np.abs(x - sol.z[0]).max():.0e}",
        )
    )

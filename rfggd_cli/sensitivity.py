r"""Forward-mode sensitivities of a rollout w.r.t. the parameters θ (paper §V-A, by forward mode).

θ has a handful of entries while the outputs are many (every margin e_k of every step, the
rewards, the C1 of the failing step), so forward mode is the cheaper direction: one pass
propagates the n_θ tangent columns X_k = ∂x_k/∂θ through the graph, where reverse mode would need
one backward pass per output row. Per feasible step k, with data D_k = (q, G, h_G)(t_k, x_k, θ):

    Z_k = ∂z_k/∂θ = S_k (∂D_k/∂x X_k + ∂D_k/∂θ)                (S_k: KKT sensitivity, qp.kkt.jvp)
    X_{k+1} = (I + Δt ∂(f + g u)/∂x) X_k + Δt g Z_k[:n_u]
    ∂e_k/∂θ = (∂h_G/∂x − ∂G/∂x · z_k) X_k + ∂h_G/∂θ − G_k Z_k
    ∂r_k/∂θ = ∂r/∂x X_k + ∂r/∂u Z_k[:n_u]
    ∂C1/∂θ and ∂G/∂θ at the failing step T:  ∂h_G/∂x X_T + ∂h_G/∂θ,  ∂G/∂x X_T + ∂G/∂θ.

The per-step Jacobians ∂D/∂x, ∂D/∂θ and those of the Euler step and the reward are evaluated for
all steps at once after the primal rollout, by complex-step differentiation of the same NumPy
model functions the rollout used (:mod:`rfggd_cli.complex_step`; exact to rounding, one batched
evaluation each); only the small recursion for X_k is sequential.
Independent check: reverse-mode autograd through :func:`rfggd_cli.qp.solve_qp` over a torch
rollout (``tests/test_sensitivity.py``) and central finite differences of fresh rollouts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rfggd_cli.closed_loop import Rollout
from rfggd_cli.complex_step import jacobians
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.qp import kkt


@dataclass
class RolloutJacobians:
    """Sensitivities of one rollout (cell b of a batch).

    T: number of feasible steps; margins: e_k (T, p); d_margins: ∂e_k/∂θ (T, p, n_θ);
    d_reward: ∂R/∂θ (n_θ,) with R = Σ_k r_k over feasible steps; d_x: ∂x_k/∂θ (T+1, n_x, n_θ);
    C1_fail, d_C1_fail: C1 and ∂C1/∂θ (p,), (p, n_θ) at the failing step (None if feasible);
    d_G_fail: ∂G/∂θ (p, n_z, n_θ) there (None if feasible).
    """

    T: int
    margins: np.ndarray
    d_margins: np.ndarray
    reward: float
    d_reward: np.ndarray
    d_x: np.ndarray
    C1_fail: np.ndarray | None
    d_C1_fail: np.ndarray | None
    d_G_fail: np.ndarray | None = None


def rollout_jacobians(
    scenario: Scenario, roll: Rollout, b: int = 0, *, dynamics: Any = None
) -> RolloutJacobians:
    """∂(margins, reward, states, failing C1)/∂θ for cell ``b`` of ``roll`` (see module doc).

    ``dynamics``: the system that stepped the cell when it is not the controller's model (a
    Monte Carlo sample's true system, :mod:`rfggd_cli.uncertainty`); additive noise does not
    change the derivatives.
    """
    ctrl, dt = scenario.controller, scenario.dt
    dyn = scenario.dynamics if dynamics is None else dynamics
    T = int(roll.time_to_infeasibility[b])
    fails = T < roll.steps
    n_eval = T + 1 if fails else T  # data Jacobians also at the failing step
    n_x, n_th, n_u = dyn.n_x, roll.theta.shape[1], dyn.n_u
    p = ctrl.n_rows
    theta = roll.theta[b]
    ts = roll.t[:n_eval]
    xs = roll.x[:n_eval, b]
    th = np.broadcast_to(theta, (n_eval, n_th))

    def data(t, x, th_):
        G, h = ctrl.constraints(t, x, th_)
        if not ctrl.conic:
            return ctrl.q(t, x), G, h
        return (ctrl.q(t, x), G, h, *ctrl.cone_blocks(t, x, G, h))

    dq, dG_all, dh, *d_cones = jacobians(data, (ts, xs, th), (1, 2))  # columns: x then θ
    dq, dG = dq[:T], dG_all[:T]
    d_x = np.zeros((T + 1, n_x, n_th))
    margins = roll.margins[:T, b]
    if T > 0:
        z = roll.z[:T, b]
        S = _step_sensitivities(ctrl, roll, b, ts[:T], xs[:T], dq, dG, dh[:T],
                                [d[:T] for d in d_cones])  # fmt: skip
        M, N = S[:, :, :n_x], S[:, :, n_x:]
        us = z[:, :n_u]

        def step(t, x, u):
            return dyn.step(t, x, u, dt)

        (J_step,) = jacobians(step, (ts[:T], xs[:T], us), (1, 2))
        A, Bu = J_step[..., :n_x], J_step[..., n_x:]
        Zs = np.empty((T, ctrl.n_z, n_th))
        for k in range(T):
            Zk = M[k] @ d_x[k] + N[k]
            Zs[k] = Zk
            d_x[k + 1] = A[k] @ d_x[k] + Bu[k] @ Zk[:n_u]
        Xk = d_x[:T]
        dGz_dx = np.einsum("kpnx,kn->kpx", dG[:, :, :, :n_x], z)
        dGz_dth = np.einsum("kpnt,kn->kpt", dG[:, :, :, n_x:], z)
        d_margins = (
            np.einsum("kpx,kxt->kpt", dh[:T, :, :n_x] - dGz_dx, Xk)
            + dh[:T, :, n_x:]
            - dGz_dth
            - np.einsum("kpn,knt->kpt", roll.G[:T, b], Zs)
        )
        reward, d_reward = 0.0, np.zeros(n_th)
        if scenario.reward is not None:
            (J_r,) = jacobians(scenario.reward, (ts[:T], xs[:T], us), (1, 2))
            d_r = np.einsum("kx,kxt->kt", J_r[:, :n_x], Xk) + np.einsum(
                "ku,kut->kt", J_r[:, n_x:], Zs[:, :n_u]
            )
            d_reward = d_r.sum(0)
            reward = float(np.sum(roll.rewards[:T, b]))
    else:
        d_margins = np.zeros((0, p, n_th))
        reward, d_reward = 0.0, np.zeros(n_th)
    C1_fail = dC1 = dG_fail = None
    if fails:
        C1_fail = roll.C1[T, b]
        dC1 = dh[T, :, :n_x] @ d_x[T] + dh[T, :, n_x:]
        dG_fail = dG_all[T, :, :, :n_x] @ d_x[T] + dG_all[T, :, :, n_x:]
    return RolloutJacobians(T, margins, d_margins, reward, d_reward, d_x, C1_fail, dC1, dG_fail)


def _step_sensitivities(
    ctrl: Any, roll: Any, b: int, ts: np.ndarray, xs: np.ndarray, dq: np.ndarray,
    dG: np.ndarray, dh: np.ndarray, d_cones: list[np.ndarray],
) -> np.ndarray:  # fmt: skip
    """S_k = ∂z_k/∂(x, θ) (T, n_z, n_x + n_θ) of the T recorded steps of cell ``b``: the QP's
    KKT sensitivities on its active set, or a conic controller's through its SOCPs (the cone
    blocks' Jacobians ``d_cones``: dA_c (T, m_c, n_z, cols), db_c (T, m_c, cols))."""
    T = ts.shape[0]
    G, h = roll.G[:T, b], roll.C1[:T, b]
    if ctrl.conic:
        dA_c, db_c = d_cones
        lin = ctrl.linear_rows
        return _socp_sensitivities(ctrl, ts, xs, G, h, dq,
                                   np.concatenate([dG[:, lin], dA_c], 1),
                                   np.concatenate([dh[:, lin], db_c], 1))  # fmt: skip
    P = np.broadcast_to(ctrl.P(), (T, ctrl.n_z, ctrl.n_z))
    return kkt.jvp(P, G, roll.z[:T, b], roll.lam[:T, b], roll.active[:T, b], None, dq, dG, dh)


def _socp_sensitivities(
    ctrl: Any, ts: np.ndarray, xs: np.ndarray, G: np.ndarray, h: np.ndarray, dq: np.ndarray,
    dA: np.ndarray, db: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """S_k = ∂z_k/∂(x, θ) (T, n_z, n_x + n_θ) of a conic controller: the steps' SOCPs (the
    standard form of :func:`rfggd_cli.policy.conic_standard_form`, whose data A, b move with
    (x, θ) as dA (T, m, n_z, cols), db (T, m, cols)) solved again in one batch for their slacks
    and duals, then differentiated by their conic KKT conditions."""
    from rfggd_cli.policy import conic_standard_form
    from rfggd_cli.socp.batch import solve_socp_batch
    from rfggd_cli.socp.derivative import socp_jvp_batch

    A, b, dims = conic_standard_form(ctrl, ts, xs, G, h)
    P = ctrl.P()
    sol = solve_socp_batch(P, np.asarray(ctrl.q(ts, xs), dtype=float), A, b, dims)
    return socp_jvp_batch(P, A, dims, sol.z, sol.s, sol.y, dq, dA, db)

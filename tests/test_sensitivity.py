"""Rollout sensitivities ∂e/∂θ, ∂R/∂θ, ∂C1/∂θ vs central differences and reverse-mode autograd."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rfggd_cli.closed_loop import rollout
from rfggd_cli.qp import solve_qp
from rfggd_cli.scenarios.car import car_scenario
from rfggd_cli.scenarios.leader_follower import leader_follower_scenario
from rfggd_cli.sensitivity import rollout_jacobians
from tests.scenarios_for_tests import obstacles_2d


def central_differences(scenario, theta, steps, T, eps=1e-6):
    """∂(margins[:T], reward sum, C1 at T)/∂θ by central differences of fresh rollouts."""
    dm, dr, dc = [], [], []
    for i in range(theta.size):
        tp, tm = theta.copy(), theta.copy()
        tp[i] += eps
        tm[i] -= eps
        rp, rm = rollout(scenario, tp, steps), rollout(scenario, tm, steps)
        assert rp.time_to_infeasibility[0] == rm.time_to_infeasibility[0] == min(T, steps)
        dm.append((rp.margins[:T, 0] - rm.margins[:T, 0]) / (2 * eps))
        dr.append((np.nansum(rp.rewards[:T, 0]) - np.nansum(rm.rewards[:T, 0])) / (2 * eps))
        if T < steps:
            dc.append((rp.C1[T, 0] - rm.C1[T, 0]) / (2 * eps))
    dc_arr = np.stack(dc, -1) if dc else None
    return np.stack(dm, -1), np.array(dr), dc_arr


def torch_rollout(scenario, theta: torch.Tensor, steps: int):
    """Independent implementation: the closed loop in torch, differentiated by reverse mode
    through solve_qp's KKT backward. Returns margins (T, p), reward sum and C1 at the failure."""
    ctrl, dyn, dt = scenario.controller, scenario.dynamics, scenario.dt
    x = torch.tensor(scenario.x0, dtype=torch.float64)[None]
    P = torch.tensor(ctrl.P())
    margins, reward = [], torch.zeros((), dtype=torch.float64)
    for k in range(steps):
        t = scenario.t0 + k * dt
        G, h = ctrl.constraints(t, x, theta[None])
        q = ctrl.q(t, x)
        sol = solve_qp(P, q, G, h)
        if not bool(sol.feasible.all()):
            return torch.stack(margins), reward, h[0]
        z = sol.z
        margins.append((h - torch.einsum("bpn,bn->bp", G, z))[0])
        u = z[:, : dyn.n_u]
        if scenario.reward is not None:
            reward = reward + scenario.reward(t, x, u)[0]
        x = dyn.step(t, x, u, dt)
    return torch.stack(margins), reward, None


CASES = {
    "car_x0_0.5": (lambda: car_scenario(), np.array([3.0, 1.0]), 150),
    "car_x0_0.1": (lambda: car_scenario(x0=0.1), np.array([0.2, 4.5]), 150),
    "obstacles_2d": (obstacles_2d, np.array([1.0, 1.5, 2.0]), 120),
    "leader_follower": (leader_follower_scenario, np.array([0.1, 0.15, 0.15, 0.15]), 40),
}


@pytest.mark.parametrize("case", CASES)
def test_forward_sensitivities_match_central_differences(case):
    make, theta, steps = CASES[case]
    sc = make()
    roll = rollout(sc, theta, steps)
    J = rollout_jacobians(sc, roll)
    dm, dr, dc = central_differences(sc, theta, steps, J.T)
    assert J.T > 10
    np.testing.assert_allclose(J.d_margins, dm, atol=1e-6, rtol=1e-6)
    np.testing.assert_allclose(J.d_reward, dr, atol=1e-6, rtol=1e-6)
    if dc is not None:
        np.testing.assert_allclose(J.d_C1_fail, dc, atol=1e-6, rtol=1e-6)
    assert np.abs(J.d_margins).max() > 1e-3  # the check is not vacuous


@pytest.mark.parametrize("case", CASES)
def test_forward_sensitivities_match_reverse_mode_autograd(case):
    make, theta, steps = CASES[case]
    sc = make()
    roll = rollout(sc, theta, steps)
    J = rollout_jacobians(sc, roll)
    th = torch.tensor(theta, requires_grad=True)
    margins, reward, C1 = torch_rollout(sc, th, steps)
    assert margins.shape[0] == J.T
    np.testing.assert_allclose(margins.detach().numpy(), J.margins, atol=1e-10)
    rows = np.random.default_rng(0).choice(J.T * margins.shape[1], size=12, replace=False)
    for r in rows:
        k, j = divmod(int(r), margins.shape[1])
        (g,) = torch.autograd.grad(margins[k, j], th, retain_graph=True)
        np.testing.assert_allclose(g.numpy(), J.d_margins[k, j], atol=1e-9)
    if sc.reward is not None:
        (g,) = torch.autograd.grad(reward, th, retain_graph=True)
        np.testing.assert_allclose(g.numpy(), J.d_reward, atol=1e-9)
    if C1 is not None:
        for j in range(C1.shape[0]):
            (g,) = torch.autograd.grad(C1[j], th, retain_graph=True)
            np.testing.assert_allclose(g.numpy(), J.d_C1_fail[j], atol=1e-9)

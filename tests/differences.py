"""Rollout sensitivities against central differences of fresh rollouts: the one check the
conic-controller tests share."""

from __future__ import annotations

from typing import Any

import numpy as np

from rfggd_cli.closed_loop import rollout
from rfggd_cli.sensitivity import rollout_jacobians

PARTS = ("x", "margins", "reward")


def check_rollout_jacobians(sc: Any, roll: Any, *, eps: float = 1e-6, tol: float = 1e-5,
                            parts: tuple[str, ...] = PARTS) -> Any:  # fmt: skip
    """∂x_k/∂θ, ∂e_k/∂θ and ∂R/∂θ (``parts``) of ``roll`` (θ₀'s rollout of ``sc`` over its
    steps) against central differences with step ``eps`` in each θ entry, to ``tol`` relative
    to the differences' size; returns the Jacobians."""
    T = roll.steps
    jac = rollout_jacobians(sc, roll)
    for i in range(sc.theta0.size):
        step = np.zeros(sc.theta0.size)
        step[i] = eps
        plus, minus = rollout(sc, sc.theta0 + step, T), rollout(sc, sc.theta0 - step, T)
        if "x" in parts:
            fd_x = (plus.x[:, 0] - minus.x[:, 0]) / (2 * eps)
            assert np.abs(jac.d_x[..., i] - fd_x).max() <= tol * (1 + np.abs(fd_x).max()), i
        if "margins" in parts:
            fd_e = (plus.margins[:, 0] - minus.margins[:, 0]) / (2 * eps)
            assert np.abs(jac.d_margins[..., i] - fd_e).max() <= tol * (1 + np.abs(fd_e).max()), i
        if "reward" in parts:
            fd_r = (plus.rewards[:, 0].sum() - minus.rewards[:, 0].sum()) / (2 * eps)
            assert abs(jac.d_reward[i] - fd_r) <= tol * (1 + abs(fd_r)), i
    return jac

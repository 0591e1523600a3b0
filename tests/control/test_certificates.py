"""Barrier and Lyapunov gradients (analytic, as used by the NumPy rollout) vs finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rfggd_cli.control.certificates import (
    AffineBarrier,
    DiskObstacle,
    DistanceBarrier,
    DistanceLyapunov,
    FieldOfViewBarrier,
    GoalLyapunov,
    SmoothMinReward,
)

LF = [
    DistanceBarrier(name="h1", param="alpha1", kind="max", s_min=0.3, s_max=3.0),
    DistanceBarrier(name="h2", param="alpha2", kind="min", s_min=0.3, s_max=3.0),
    FieldOfViewBarrier(name="h3", param="alpha3", fov_deg=60.0),
    DistanceLyapunov(name="V", param="k", s_d=1.65),
]
OTHER = [
    (AffineBarrier(name="h2", param="b", w=(-1.0,), c0=1.0, c1=0.3), 1),
    (DiskObstacle(name="o", param="a", center=(1.0, 0.2), radius=0.4, n_x=2), 2),
    (GoalLyapunov(name="g", param="k", goal=(3.0, 0.0), n_x=2), 2),
]


def fd_grads(cert, t, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in range(x.shape[-1]):
        e = np.zeros_like(x)
        e[..., i] = eps
        g[..., i] = (cert.value(t, x + e) - cert.value(t, x - e)) / (2 * eps)
    dt = (cert.value(t + eps, x) - cert.value(t - eps, x)) / (2 * eps)
    return dt, g


@pytest.mark.parametrize("cert", LF, ids=lambda c: c.name)
def test_leader_follower_certificate_gradients(cert):
    rng = np.random.default_rng(1)
    x = np.column_stack(
        [
            rng.normal(size=(20, 2)),
            rng.uniform(-3, 3, 20),
            rng.normal(size=(20, 2)) + np.array([1.5, 0.0]),
        ]
    )
    h, dh_dt, grad = cert.value_and_grads(0.3, x)
    np.testing.assert_allclose(h, cert.value(0.3, x), atol=1e-14)
    fd_t, fd_x = fd_grads(cert, 0.3, x)
    np.testing.assert_allclose(grad, fd_x, atol=1e-7, rtol=1e-6)
    np.testing.assert_allclose(dh_dt, fd_t, atol=1e-7)
    # torch evaluation agrees with NumPy, and autograd agrees with the analytic gradient
    xt = torch.tensor(x, requires_grad=True)
    ht = cert.value(0.3, xt)
    (gt,) = torch.autograd.grad(ht.sum(), xt)
    np.testing.assert_allclose(gt.numpy(), grad, atol=1e-12)


@pytest.mark.parametrize(("cert", "n_x"), OTHER, ids=lambda c: getattr(c, "name", ""))
def test_other_certificate_gradients(cert, n_x):
    x = np.random.default_rng(2).normal(size=(10, n_x))
    _, dh_dt, grad = cert.value_and_grads(0.7, x)
    fd_t, fd_x = fd_grads(cert, 0.7, x)
    np.testing.assert_allclose(grad, fd_x, atol=1e-7)
    np.testing.assert_allclose(dh_dt, fd_t, atol=1e-7)


def test_leader_follower_barrier_values_at_known_geometry():
    # leader 1.65 m straight ahead: h3 = 1 (centre of the FoV), V = 0, h1 + h2 = 1
    x = np.array([[0.0, 0.0, 0.0, 1.65, 0.0]])
    h1, h2, h3, V = (c.value(0.0, x)[0] for c in LF)
    assert h3 == pytest.approx(1.0) and V == pytest.approx(0.0)
    assert h1 + h2 == pytest.approx(1.0)
    # leader at the FoV edge (30° off the heading): h3 = 0
    x = np.array([[0.0, 0.0, 0.0, np.cos(np.pi / 6), np.sin(np.pi / 6)]])
    assert LF[2].value(0.0, x)[0] == pytest.approx(0.0, abs=1e-12)


def test_smooth_min_reward_is_below_the_min_and_close_to_it():
    r = SmoothMinReward(barriers=tuple(LF[:3]), rho=10.0)
    x = np.array([[0.0, 0.0, 0.3, 1.2, 0.4]])
    hs = np.array([c.value(0.0, x)[0] for c in LF[:3]])
    val = r(0.0, x, np.zeros((1, 2)))[0]
    assert hs.min() - np.log(3) / 10 <= val <= hs.min()

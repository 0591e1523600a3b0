"""The compiled leader-follower rows equal the generic CBF-CLF-QP code to the bit.

:mod:`rfggd_cli.scenarios._leader_follower_kernel` claims every floating-point operation in the
NumPy code's order; these tests hold it to that on random states and parameters, for every
variant a config can build (input bounds, a constant or tuned margin, a mismatched
leader), through whole rollouts and an online run, and check that arrays it does
not handle (complex, torch) and controllers it does not support take the generic path.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config
from rfggd_cli.control.scenario import with_margin
from rfggd_cli.online import run_online
from rfggd_cli.scenarios import _leader_follower_kernel as leader_follower_kernel
from rfggd_cli.scenarios import build_scenario

LF = Path(__file__).resolve().parents[1] / "configs" / "leader_follower.yaml"
BOUNDS = "controller.input_bounds={v: [-4, 4], omega: [-3, 5]}"


def generic(scenario):
    """The same scenario with the compiled path switched off."""
    return dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, compiled=None)
    )


def variants():
    plain = build_scenario(load_config(LF))
    bounded = build_scenario(load_config(LF, [BOUNDS]))
    leader = dataclasses.replace(
        plain,
        controller=dataclasses.replace(
            plain.controller,
            dynamics=dataclasses.replace(plain.controller.dynamics, leader_amplitude_y=10.5),
        ),
    )
    return {
        "plain": plain,
        "bounded": bounded,
        "margin": with_margin(plain, 0.05, False, 1.0),
        "tuned margin": with_margin(bounded, 0.2, True, 1.0),
        "mismatched leader": leader,
    }


VARIANTS = variants()


@pytest.mark.parametrize("name", list(VARIANTS))
def test_rows_equal_the_generic_code_to_the_bit(name: str) -> None:
    scenario = VARIANTS[name]
    assert leader_follower_kernel.supports(scenario.controller)
    rng = np.random.default_rng(7)
    B = 400
    x = rng.normal(size=(B, 5)) * np.array([3.0, 3.0, 4.0, 3.0, 3.0])
    theta = np.exp(rng.uniform(-4.0, 3.0, size=(B, scenario.theta0.size)))
    for t in (0.0, 0.01, 1.2345, 9.99):
        fast = leader_follower_kernel.step_data(scenario.controller, t, x, theta)
        assert fast is not None
        slow = generic(scenario).controller.step_data(t, x, theta)
        for a, b, what in zip(fast, slow, ("G", "h", "f", "g"), strict=True):
            assert a.shape == b.shape, what
            np.testing.assert_array_equal(a, b, err_msg=f"{name}: {what} at t = {t}")


@pytest.mark.parametrize("name", ["plain", "bounded", "tuned margin"])
def test_rollouts_equal_the_generic_code_to_the_bit(name: str) -> None:
    scenario = VARIANTS[name]
    rng = np.random.default_rng(3)
    theta = scenario.theta0 * rng.uniform(0.5, 20.0, size=(6, scenario.theta0.size))
    fast = rollout(scenario, theta, 300)
    slow = rollout(generic(scenario), theta, 300)
    np.testing.assert_array_equal(fast.time_to_infeasibility, slow.time_to_infeasibility)
    for field in ("x", "z", "lam", "active", "margins", "C1", "G", "rewards", "status"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field), err_msg=field)
    assert fast.time_to_infeasibility.min() < 300 or name == "plain"  # failures are covered


def test_an_online_run_is_the_same_with_and_without_the_kernel() -> None:
    config = load_config(LF, ["steps=120", "adaptation.horizon=10", BOUNDS])
    scenario = build_scenario(config)
    fast = run_online(scenario, 120, 10, config.adapt_settings())
    slow = run_online(generic(scenario), 120, 10, config.adapt_settings())
    np.testing.assert_array_equal(fast.theta_path, slow.theta_path)
    np.testing.assert_array_equal(fast.roll.x, slow.roll.x)
    assert (fast.accepted, fast.rejected) == (slow.accepted, slow.rejected)
    assert fast.accepted > 0


def test_arrays_it_does_not_handle_take_the_generic_path() -> None:
    scenario = VARIANTS["bounded"]
    ctrl = scenario.controller
    x = np.tile(scenario.x0, (2, 1))
    theta = np.tile(scenario.theta0, (2, 1))
    assert leader_follower_kernel.step_data(ctrl, 0.1, x + 0j, theta) is None  # complex step
    assert leader_follower_kernel.step_data(ctrl, np.array([0.1, 0.2]), x, theta) is None
    torch = pytest.importorskip("torch")
    assert leader_follower_kernel.step_data(ctrl, 0.1, torch.tensor(x), theta) is None
    # the complex path is still the generic code: its real part is the real rows (to the
    # rounding of complex sqrt and trigonometry)
    G, h, _, _ = ctrl.step_data(0.1, x + 0j, theta + 0j)
    G_real, h_real, _, _ = ctrl.step_data(0.1, x, theta)
    assert np.iscomplexobj(G) and np.iscomplexobj(h)
    np.testing.assert_allclose(G.real, G_real, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(h.real, h_real, rtol=1e-14, atol=1e-15)


def test_a_controller_it_does_not_support_is_left_to_the_generic_code() -> None:
    ctrl = VARIANTS["plain"].controller
    swapped = dataclasses.replace(
        ctrl, barriers=(ctrl.barriers[1], ctrl.barriers[0], ctrl.barriers[2])
    )
    assert not leader_follower_kernel.supports(swapped)
    x = np.tile(VARIANTS["plain"].x0, (1, 1))
    theta = np.tile(VARIANTS["plain"].theta0, (1, 1))
    assert leader_follower_kernel.step_data(swapped, 0.0, x, theta) is None
    _, h, _, _ = swapped.step_data(0.0, x, theta)  # generic rows, in the swapped order
    _, h0, _, _ = ctrl.step_data(0.0, x, theta)
    np.testing.assert_array_equal(h[:, [1, 0, 2, 3]], h0)

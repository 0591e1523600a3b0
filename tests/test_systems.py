"""Expression-defined systems against the hand-written scenarios they restate, cell by cell."""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.sensitivity import rollout_jacobians
from rfggd_cli.sweep import run_sweep
from tests.paths import CONFIGS
from tests.test_sensitivity import central_differences


def sweep_rows(config_name, overrides):
    cfg = load_config(CONFIGS / config_name, overrides)
    result = run_sweep(cfg)
    return {name: result.column(name) for name in result.columns}


CAR_GRID = [
    "sweep.axes.a.start=0.1", "sweep.axes.a.stop=100", "sweep.axes.a.num=25",
    "sweep.axes.b.start=0.1", "sweep.axes.b.stop=100", "sweep.axes.b.num=25",
]  # fmt: skip


@pytest.mark.parametrize("x0", [0.5, 0.1])
def test_car_system_equals_the_car_in_every_cell(x0):
    builtin = sweep_rows("car.yaml", [*CAR_GRID, f"car.x0={x0}"])
    written = sweep_rows("car_system.yaml", [*CAR_GRID, f"system.x0.0={x0}"])
    assert builtin["time_to_infeasibility"] == written["time_to_infeasibility"]
    assert builtin["status"] == written["status"]
    tti = np.array(builtin["time_to_infeasibility"], dtype=int)
    assert tti.min() < 60 and tti.max() == 142  # the grid spans short runs and the limit


def test_leader_follower_system_equals_the_leader_follower_in_every_cell():
    axes = [
        "sweep.axes={alpha1: {values: [0.15, 6.0]}, alpha2: {values: [0.15, 6.0]},"
        " alpha3: {values: [0.15, 20.0]}, k: {values: [0.0, 0.1]}}",
        "steps=300", "adaptation.method=none",
        "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}",
    ]  # fmt: skip
    builtin = sweep_rows("leader_follower.yaml", axes)
    written = sweep_rows("leader_follower_system.yaml", axes)
    assert builtin["time_to_infeasibility"] == written["time_to_infeasibility"]
    rb = np.array(builtin["reward_sum"], dtype=float)
    rw = np.array(written["reward_sum"], dtype=float)
    np.testing.assert_allclose(rw, rb, rtol=1e-9)
    tti = np.array(builtin["time_to_infeasibility"], dtype=int)
    assert tti.min() < 300 and tti.max() == 300  # infeasible and feasible cells both occur


def test_leader_follower_system_trajectory_equals_the_builtin_one():
    b = build_scenario(load_config(CONFIGS / "leader_follower.yaml"))
    w = build_scenario(load_config(CONFIGS / "leader_follower_system.yaml"))
    rb = rollout(b, b.theta0, 400)
    rw = rollout(w, w.theta_from(b.params_dict(b.theta0)), 400)
    np.testing.assert_allclose(rw.x, rb.x, rtol=0, atol=1e-11)
    np.testing.assert_allclose(rw.z, rb.z, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rw.rewards, rb.rewards, rtol=0, atol=1e-12)


def test_double_integrator_reference_run_is_infeasible_at_step_121():
    cfg = load_config(CONFIGS / "double_integrator.yaml",
                      ["controller.params.p1=10", "controller.params.p2=3"])  # fmt: skip
    sc = build_scenario(cfg)
    roll = rollout(sc, sc.theta0, cfg.steps)
    assert int(roll.time_to_infeasibility[0]) == 121
    # the defaults p1 = p2 = k = 1 pass the obstacle and stay feasible
    sc1 = build_scenario(load_config(CONFIGS / "double_integrator.yaml"))
    roll1 = rollout(sc1, sc1.theta0, 500)
    assert roll1.feasible[0]
    h = sc1.controller.barriers[0].value(roll1.t, roll1.x[:, 0])
    assert h.min() > 0 and np.hypot(*(roll1.x[-1, 0, :2] - [8.0, 0.0])) < 0.3


def test_acc_with_a_large_alpha_runs_into_the_braking_limit():
    cfg = load_config(CONFIGS / "acc.yaml", ["controller.params.alpha=5"])
    sc = build_scenario(cfg)
    roll = rollout(sc, sc.theta0, cfg.steps)
    T = int(roll.time_to_infeasibility[0])
    assert 200 < T < 400  # after about 6 s (dt = 0.02 s)
    # at the failing step the barrier asks for more braking than the bound allows:
    # CBF row (τ/M) u ≤ h_G, i.e. u ≤ h_G M/τ < −0.3 M g
    G, h = roll.G[T, 0], roll.C1[T, 0]
    assert h[0] / G[0, 0] < -0.3 * 1650 * 9.81 < roll.z[T - 1, 0, 0]


CASES = {
    "car_system": ("car_system.yaml", [], 150),
    "double_integrator_hocbf": (
        "double_integrator.yaml", ["controller.params.p1=10", "controller.params.p2=3"], 130
    ),
    "acc": ("acc.yaml", ["controller.params.alpha=0.5"], 200),
    "leader_follower_system": ("leader_follower_system.yaml", [], 40),
}  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_expression_sensitivities_match_central_differences(case):
    name, overrides, steps = CASES[case]
    sc = build_scenario(load_config(CONFIGS / name, overrides))
    roll = rollout(sc, sc.theta0, steps)
    J = rollout_jacobians(sc, roll)
    dm, dr, dc = central_differences(sc, sc.theta0.copy(), steps, J.T)
    np.testing.assert_allclose(J.d_margins, dm, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(J.d_reward, dr, atol=1e-5, rtol=1e-5)
    if dc is not None:
        np.testing.assert_allclose(J.d_C1_fail, dc, atol=1e-5, rtol=1e-5)
    assert np.abs(J.d_margins).max() > 1e-3


@pytest.mark.parametrize(
    ("written", "builtin", "steps"),
    [
        ("car_system.yaml", "car.yaml", 150),
        ("leader_follower_system.yaml", "leader_follower.yaml", 60),
    ],
)  # fmt: skip
def test_expression_sensitivities_equal_the_hand_written_ones(written, builtin, steps):
    """sympy-derived gradients against the hand-written certificate gradients of the built-in
    scenario: an independent implementation of the same Jacobians."""
    b = build_scenario(load_config(CONFIGS / builtin))
    w = build_scenario(load_config(CONFIGS / written))
    theta_w = w.theta_from(b.params_dict(b.theta0))
    order = [list(b.param_names).index(n) for n in w.param_names]
    Jb = rollout_jacobians(b, rollout(b, b.theta0, steps))
    Jw = rollout_jacobians(w, rollout(w, theta_w, steps))
    assert Jb.T == Jw.T
    np.testing.assert_allclose(Jw.d_margins, Jb.d_margins[..., order], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(Jw.d_reward, Jb.d_reward[order], rtol=1e-8, atol=1e-10)

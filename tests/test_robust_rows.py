"""Robust barrier rows (``system.barriers.i.robust: {sigma: σ}``): h_G − G z ≥ σ‖(1, u)‖₂ as a
second-order cone. A one-state case solved by hand; every step of the shipped robust ACC
against cvxpy + Clarabel; one step's gradients against cvxpylayers; rollout sensitivities and
Case 2's minimum-slack problem with the cone against differences and an independent cvxpy
solve; the CLI's lines and refusals; RFGGD making the shipped config feasible."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli import Controller
from rfggd_cli.adapt.assess import assess_theta, differentiate, minimum_slacks
from rfggd_cli.adapt.cone_slacks import step_cones
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config, parse_config
from rfggd_cli.policy import evaluate_policy
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.socp import NormCone, socp_from_rows, solve_socp
from tests.differences import check_rollout_jacobians
from tests.paths import CONFIGS
from tests.socp.problems import RowProblem, check_against_cvxpylayers, reference_solution

ACC = str(CONFIGS / "acc_robust.yaml")
runner = CliRunner()


def one_state(sigma: float | str | None) -> dict:
    """ẋ = u, h = x (rate α = 1), cost (u + 3)²: the barrier row u + x ≥ σ‖(1, u)‖."""
    barrier = {"name": "wall", "h": "x", "rate": "alpha"}
    if sigma is not None:
        barrier["robust"] = {"sigma": sigma}
    return {"scenario": "system", "dt": 0.01, "steps": 3,
            "system": {"states": ["x"], "inputs": ["u"], "x0": [1.0], "f": ["0"], "g": [["1"]],
                       "barriers": [barrier], "cost": "(u + 3)**2"},
            "controller": {"params": {"alpha": 1.0}}}  # fmt: skip


def test_one_state_by_hand():
    """At x = 1, σ = ½: u + 1 = ½√(1 + u²), i.e. ¾u² + 2u + ¾ = 0 with u ≥ −1, so
    u* = (−2 + √1.75)/1.5; the plain row gives u* = −1; σ = x/2 (an expression) the same at
    x = 1; the multiplier is the cone's first dual entry, the margin h − G z = σ‖(1, u*)‖."""
    want = (-2 + math.sqrt(1.75)) / 1.5
    for sigma in (0.5, "x/2"):
        sc = build_scenario(parse_config(one_state(sigma)))
        step = evaluate_policy(sc.controller, 0.0, sc.x0[None], sc.theta0[None])
        assert step.z[0, 0] == pytest.approx(want, abs=1e-10)
        margin = step.h[0, 0] - step.G[0, 0] @ step.z[0]
        assert margin == pytest.approx(0.5 * math.hypot(1.0, want), abs=1e-10)
        assert step.lam[0, 0] > 0 and step.active[0, 0]
        u, info = Controller.from_config(parse_config(one_state(sigma)))(0.0, [1.0])
        assert u[0] == pytest.approx(want, abs=1e-10) and info.active == ("cbf_wall",)
    plain = build_scenario(parse_config(one_state(None)))
    step = evaluate_policy(plain.controller, 0.0, plain.x0[None], plain.theta0[None])
    assert step.z[0, 0] == pytest.approx(-1.0, abs=1e-10)


@pytest.fixture(scope="module")
def acc():
    sc = build_scenario(load_config(ACC))
    return sc, rollout(sc, sc.theta0, 1000)


def _rows_and_cones(sc, t, x, theta):
    """The step's linear rows (all but the robust one) and its cone, as cvxpy writes them."""
    ctrl = sc.controller
    G, h, _, _ = ctrl.generic_step_data(t, x[None], theta[None])
    G, h = G[0], h[0]
    (rr,) = ctrl.robust
    sigma = float(rr.value(t, x[None])[0])
    F = np.zeros((2, ctrl.n_z))
    F[1, 0] = sigma
    cone = NormCone(F, np.array([sigma, 0.0]), -G[rr.row], float(h[rr.row]))
    lin = ctrl.linear_rows
    return G, h, lin, cone, sigma


@pytest.mark.parametrize("stride", [2, pytest.param(1, marks=pytest.mark.slow)])
def test_every_step_of_the_robust_acc_is_the_socp_cvxpy_solves(acc, stride):
    """Every second step of θ₀'s run (every step in ``make test-slow``), and every step of its
    last 20, until it fails (step 298: the cone asks for more braking than |u| ≤ 1 gives),
    against cvxpy + Clarabel refined on the active constraints; the cone holds at every step
    and is active on steps 290–297."""
    sc, roll = acc
    ctrl = sc.controller
    T = int(roll.time_to_infeasibility[0])
    assert T == 298
    compared = active = 0
    for k in sorted({*range(0, T, stride), *range(T - 20, T)}):
        t, x = roll.t[k], roll.x[k, 0]
        G, h, lin, cone, sigma = _rows_and_cones(sc, t, x, sc.theta0)
        ref = reference_solution(RowProblem(ctrl.P(), ctrl.q(t, x[None])[0], G[lin], h[lin],
                                            [cone]))  # fmt: skip
        z = roll.z[k, 0]
        assert h[0] - G[0] @ z >= sigma * math.hypot(1.0, z[0]) - 1e-9, k
        active += bool(roll.active[k, 0, 0])
        if ref.refined:
            np.testing.assert_allclose(z, ref.z, atol=1e-7, err_msg=f"step {k}")
            compared += 1
    assert compared >= 0.95 * len({*range(0, T, stride), *range(T - 20, T)}) and active == 8


def test_gradients_of_a_robust_acc_step_against_cvxpylayers(acc):
    """∂(wᵀz)/∂(q, G, h, the cone's F, g, c, d) of step 294 (the cone active), by rfggd's
    conic KKT derivative and by cvxpylayers (diffcp with Clarabel)."""
    sc, roll = acc
    ctrl = sc.controller
    k = 294
    t, x = roll.t[k], roll.x[k, 0]
    assert roll.active[k, 0, 0]
    G, h, lin, cone, _ = _rows_and_cones(sc, t, x, sc.theta0)
    prob = RowProblem(ctrl.P(), ctrl.q(t, x[None])[0], G[lin], h[lin], [cone])
    assert solve_socp(socp_from_rows(prob.P, prob.q, prob.G, prob.h, prob.cones)).z == \
        pytest.approx(roll.z[k, 0], abs=1e-9)  # fmt: skip
    assert check_against_cvxpylayers(prob, np.array([1.0, -0.3])) > 0.0


def test_rollout_sensitivities_through_the_robust_cone_against_differences(acc):
    """∂x_k/∂θ, ∂e_k/∂θ, ∂R/∂θ over the 297 steps before θ₀ fails (the cone, whose σ(v) moves
    with the state, active on the last 7), against central differences of fresh rollouts."""
    sc, _ = acc
    T = 297
    roll = rollout(sc, sc.theta0, T)
    assert roll.active[:, 0, 0].sum() == 7
    check_rollout_jacobians(sc, roll, eps=1e-6)


def test_the_minimum_slack_problem_relaxes_the_robust_cone(acc):
    """At the failing step 298, rows scaled to unit norm in u (the barrier's G is 0.3 g τ > 0):
    the cone relaxed by s₀ and the bound −u ≤ 1 + s₃ conflict, so u = −1 − s₃ and
    s₀(u) = σ√(1 + u²)/n₀ − C1₀/n₀ + u; min s₀² + s₃² over s₃ by a scalar minimiser (the
    upper bound and the CLF row never limit)."""
    from scipy.optimize import minimize_scalar

    sc, roll = acc
    T = 298
    G, C1 = roll.G[T, 0], roll.C1[T, 0]
    assert sc.controller.row_names == ("cbf_headway", "clf_speed", "u_max", "u_min")
    cones = step_cones(sc.controller, float(roll.t[T]), roll.x[T, 0])
    slacks, weights, z = minimum_slacks(G, C1, 1, cones)
    sigma, n0 = cones.robust[0][1], G[0, 0]
    assert n0 > 0 and C1[3] == 1.0

    def s0(s3: float) -> float:
        u = -1.0 - s3
        return sigma * math.hypot(1.0, u) / n0 - C1[0] / n0 + u

    best = minimize_scalar(lambda s3: s0(s3) ** 2 + s3**2, bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-12})  # fmt: skip
    np.testing.assert_allclose(slacks, [s0(best.x), 0.0, 0.0, best.x], atol=1e-7)
    assert z[0] == pytest.approx(-1.0 - best.x, abs=1e-7)
    assert slacks[0] > 1e-3 and weights[0] == pytest.approx(slacks[0] / n0)
    a = assess_theta(sc, sc.theta0, 1000)
    assert a.T == T and a.limiting == ("cbf_headway", "u_min")


def test_the_case2_direction_through_the_robust_row_against_differences():
    """c = Σ w_j(∇θC1_j − ∇θG_j z* − ‖(1, u*)‖∇θσ_j) (σ(v_T) moves with α through the
    state): −∂I/∂α against central differences of I at step 298 (which does not move).
    Leaving the σ term out is 0.8 % off (2.50059e-4 against 2.48061e-4)."""
    sc = build_scenario(load_config(ACC))
    a = differentiate(sc, assess_theta(sc, sc.theta0, 1000))
    assert a.T == 298 and a.infeasibility > 0
    eps = 1e-5
    step = np.array([eps, 0.0])
    plus, minus = assess_theta(sc, sc.theta0 + step, 1000), assess_theta(sc, sc.theta0 - step, 1000)
    assert plus.T == minus.T == 298
    fd = -(plus.infeasibility - minus.infeasibility) / (2 * eps)
    print(f"c_alpha {a.direction[0]:.9g}, differences {fd:.9g}")
    assert a.direction[0] == pytest.approx(fd, rel=1e-4)


def test_validate_prints_the_robust_cone():
    res = runner.invoke(app, ["validate", ACC])
    assert res.exit_code == 0, res.output
    assert ("# cone cbf_headway: margin ≥ σ‖(1, u)‖₂ with σ = tau*sqrt(((f0 + 6*v + 0.3*v**2)"
            "/1500 - (f0 + 4*v + 0.2*v**2)/1800)**2 + (0.1*0.3*g)**2)  (system.barriers.0."
            "robust: the row as a second-order cone of size 3; the controller is an SOCP)"
            ) in res.output.splitlines()  # fmt: skip


@pytest.mark.parametrize(
    ("sets", "line"),
    [
        (["system.barriers.0.robust.sigma=import os"],
         "error: system.barriers.0.robust.sigma: is not a valid expression at column 1: "
         "invalid syntax"),
        (["system.barriers.0.robust.sigma=1/(v - v)"],
         "error: system.barriers.0.robust.sigma: is not a finite real number: it contains a "
         "division by zero, e.g. 1/0 or log(0)"),
        (["system.barriers.0.robust.sigma=-1"],
         "error: system.barriers.0.robust.sigma: expected a size of the error, ≥ 0, got -1"),
        (["system.barriers.0.robust.sigma=.inf"],
         "error: system.barriers.0.robust.sigma: expected a finite number or an expression, got "
         "inf"),
        (["system.barriers.0.robust={sigma: 1, scale: 2}"],
         "error: system.barriers.0.robust.scale: unknown key"),
        (["system.clfs.0.robust.sigma=__import__('os')"],
         "error: system.clfs.0.robust.sigma: function `__import__` is not allowed (allowed: "
         "sin, cos, tan, exp, log, sqrt, abs, tanh, atan2)"),
    ],
)  # fmt: skip
def test_bad_robust_rows_exit_2_with_one_line(sets, line):
    res = runner.invoke(app, ["validate", ACC, *[a for s in sets for a in ("--set", s)]])
    assert res.exit_code == 2, res.output
    assert line in res.output.splitlines(), res.output


@pytest.mark.slow
def test_rfggd_makes_the_robust_acc_feasible():
    """From α = k = 5, infeasible at step 298 on the model: feasible over all 1000 steps."""
    from rfggd_cli.experiment import run_experiment

    cfg = load_config(ACC, ["uncertainty.samples=4"])
    result = run_experiment(cfg)
    assert result.metrics["initial_time_to_infeasibility"] == 298
    assert result.metrics["time_to_infeasibility"] == 1000 and result.metrics["feasible"]


def test_a_sweep_and_black_box_methods_run_on_the_robust_acc(tmp_path):
    """`rfggd sweep` (each cell's time to infeasibility its own rollout's) and `rfggd compare
    --methods` on the robust barrier's SOCP controller."""
    short = ["--set", "steps=320", "--set", "uncertainty.samples=2"]
    axes = "sweep.axes={alpha: {values: [0.5, 5.0]}, k: {values: [0.0, 5.0]}}"
    res = runner.invoke(app, ["sweep", ACC, *short, "--set", axes, "--out", str(tmp_path / "s"),
                              "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    cells = np.genfromtxt(tmp_path / "s" / "heatmap.csv", delimiter=",", names=True)
    steps = cells["time_to_infeasibility"]
    assert (steps == 320).any() and (steps < 320).any()  # α = 5, k = 5 fails at 298
    for cell in cells:
        params = f"controller.params={{alpha: {cell['alpha']}, k: {cell['k']}}}"
        sc = build_scenario(load_config(ACC, ["steps=320", params]))
        assert cell["time_to_infeasibility"] == rollout(sc, sc.theta0, 320).time_to_infeasibility[0]
    res = runner.invoke(app, ["compare", ACC, *short, "--methods", "constant,random", "--budget",
                              "3", "--seeds", "1", "--out", str(tmp_path / "c"), "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output


def test_a_robust_clf_row_covers_its_error_with_its_slack():
    """`system.clfs.0.robust`: the CLF row V̇ + kV − δ ≤ −σ‖(1, u)‖, its slack δ grown to
    cover the cone (the row's margin is σ‖(1, u)‖ where the CLF binds); the barrier plain."""
    sc = build_scenario(load_config(ACC, ["system.barriers.0.robust=null",
                                          "system.clfs.0.robust={sigma: 0.5}"]))  # fmt: skip
    (rr,) = sc.controller.robust
    assert (rr.row, rr.name) == (1, "clf_speed")
    roll = rollout(sc, sc.theta_from({"alpha": 0.5, "k": 1.0}), 200)
    assert roll.time_to_infeasibility[0] == 200
    cover = 0.5 * np.hypot(1.0, roll.z[:, 0, 0])
    margin = roll.margins[:, 0, 1]
    assert (margin >= cover - 1e-9).all() and np.isclose(margin, cover, atol=1e-7).sum() >= 100

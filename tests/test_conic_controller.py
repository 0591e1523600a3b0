"""Controllers with norm bounds on their inputs (``controller.input_norm_bounds``): SOCPs in the
closed loop, against an independent cvxpy solve of every step, through the CLI, in sweeps and
black-box comparisons, in a user's own loop; rollout sensitivities through the SOCPs against
differences; RFGGD's Case 2 with the cones in the minimum-slack problem, and RFGGD making an
infeasible start feasible."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli import Controller
from rfggd_cli.adapt.assess import assess_theta, differentiate
from rfggd_cli.cli import app
from rfggd_cli.closed_loop import rollout
from rfggd_cli.config import load_config
from rfggd_cli.experiment import run_experiment
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.socp import NormCone
from tests.differences import check_rollout_jacobians
from tests.paths import CONFIGS
from tests.socp.problems import RowProblem, check_against_cvxpylayers, reference_solution

DI = str(CONFIGS / "double_integrator.yaml")
DISC = ["controller.input_bounds={}", "controller.input_norm_bounds=[{inputs: [ax, ay], max: 1.0}]",
        "adaptation.method=none"]  # fmt: skip
runner = CliRunner()


@pytest.fixture(scope="module")
def disc_run():
    sc = build_scenario(load_config(DI, DISC))
    return sc, rollout(sc, sc.theta0, 500)


def test_every_step_is_the_socp_cvxpy_solves(disc_run):
    """Steps 0, 5, 10, … of the rollout: z against cvxpy + Clarabel on the same rows and the
    disc ‖(ax, ay)‖ ≤ 1, refined on the active constraints (tests/socp/problems.py)."""
    sc, roll = disc_run
    ctrl = sc.controller
    disc = NormCone(np.eye(3)[:2], np.zeros(2), np.zeros(3), 1.0)
    compared = 0
    for k in range(0, 500, 5):
        t, x = roll.t[k], roll.x[k]
        G, h, _, _ = ctrl.generic_step_data(t, x, sc.theta0[None])
        ref = reference_solution(RowProblem(ctrl.P(), ctrl.q(t, x)[0], G[0], h[0], [disc]))
        assert ref.z is not None, k
        if ref.refined:
            np.testing.assert_allclose(roll.z[k, 0], ref.z, atol=1e-7, err_msg=f"step {k}")
            compared += 1
    assert compared >= 95


def test_the_disc_bounds_the_input_and_is_not_the_box(disc_run):
    _, roll = disc_run
    norm = np.linalg.norm(roll.z[:, 0, :2], axis=1)
    assert roll.time_to_infeasibility[0] == 500 and norm.max() <= 1.0 + 1e-9
    assert (norm > 1.0 - 1e-6).sum() >= 20  # the bound is active on part of the run
    box = build_scenario(load_config(DI, ["adaptation.method=none"]))
    box_norm = np.linalg.norm(rollout(box, box.theta0, 500).z[:, 0, :2], axis=1)
    assert box_norm.max() > 1.3  # |ax|, |ay| ≤ 1 lets ‖a‖ reach √2


def test_validate_prints_the_cone_and_run_writes_the_run(tmp_path):
    sets = [a for s in DISC for a in ("--set", s)]
    res = runner.invoke(app, ["validate", DI, *sets])
    assert res.exit_code == 0, res.output
    assert "# cone norm_ax_ay: ‖(ax, ay)‖₂ ≤ 1  (controller.input_norm_bounds.0: a second-order " \
           "cone of size 3; the controller is an SOCP)" in res.output  # fmt: skip
    res = runner.invoke(app, ["run", DI, *sets, "--out", str(tmp_path / "run"), "-q"])
    assert res.exit_code == 0, res.output
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["time_to_infeasibility"] == 500
    trajectory = np.genfromtxt(tmp_path / "run" / "trajectory.csv", delimiter=",", names=True)
    assert np.hypot(trajectory["ax"], trajectory["ay"]).max() <= 1.0 + 1e-9


@pytest.mark.parametrize(
    ("sets", "line"),
    [
        (["controller.input_norm_bounds=[{inputs: [ax, az], max: 1}]", "adaptation.method=none"],
         "error: controller.input_norm_bounds.0.inputs: az is not an input of scenario system "
         "(expected ax, ay)"),
        (["controller.input_norm_bounds=[{inputs: [ax, ax], max: 1}]"],
         "error: controller.input_norm_bounds.0.inputs: expected distinct inputs, got "
         "['ax', 'ax']"),
        (["controller.input_norm_bounds=[{inputs: [ax], max: 0}]"],
         "error: controller.input_norm_bounds.0.max: expected a number > 0 or an expression, "
         "got 0"),
    ],
)  # fmt: skip
def test_bad_norm_bounds_exit_2_with_one_line(sets, line):
    res = runner.invoke(app, ["validate", DI, *[a for s in sets for a in ("--set", s)]])
    assert res.exit_code == 2 and line in res.output.splitlines(), res.output


def test_a_sweep_and_black_box_methods_run_on_the_socp(tmp_path):
    sets = [a for s in DISC for a in ("--set", s)]
    axes = "sweep.axes={p1: {values: [0.2, 2.0]}, p2: {values: [0.3, 3.0]}}"
    res = runner.invoke(app, ["sweep", DI, *sets, "--set", axes, "--out", str(tmp_path / "s"),
                              "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    cells = np.genfromtxt(tmp_path / "s" / "heatmap.csv", delimiter=",", names=True)
    for cell in cells:  # each cell's time to infeasibility is its own rollout's
        sc = build_scenario(load_config(DI, [*DISC, f"controller.params.p1={cell['p1']}",
                                             f"controller.params.p2={cell['p2']}"]))  # fmt: skip
        assert cell["time_to_infeasibility"] == rollout(sc, sc.theta0, 500).time_to_infeasibility[0]
    res = runner.invoke(app, ["compare", DI, *sets, "--methods", "constant,random", "--budget",
                              "4", "--seeds", "1", "--out", str(tmp_path / "c"), "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output


def test_the_controller_in_a_users_loop(disc_run):
    sc, roll = disc_run
    ctrl = Controller.from_config(load_config(DI, DISC))
    u, _ = ctrl(0.0, sc.x0[:4])
    np.testing.assert_allclose(u, roll.z[0, 0, :2], atol=1e-12)


def test_rollout_sensitivities_through_the_socp_against_differences(disc_run):
    """∂x_k/∂θ, ∂e_k/∂θ and ∂R/∂θ of the first 200 steps (the disc active on some of them)
    through the steps' conic KKT conditions, against central differences of fresh rollouts."""
    sc, _ = disc_run
    T = 200
    roll = rollout(sc, sc.theta0, T)
    assert (np.linalg.norm(roll.z[:, 0, :2], axis=1) > 1.0 - 1e-6).sum() >= 5
    assert check_rollout_jacobians(sc, roll, eps=1e-6).T == T


START = ["controller.params.p1=10", "controller.params.p2=3"]  # infeasible at step 120


def test_the_case2_direction_with_the_disc_is_minus_the_gradient_of_the_infeasibility():
    """I = ½(Σ s_j² + t²) with the disc's slack t; c = −∇θI by the envelope theorem, against
    central differences of I at the failing step 120 (which does not move)."""
    sc = build_scenario(load_config(DI, [*DISC, *START]))
    a = differentiate(sc, assess_theta(sc, sc.theta0, 500))
    assert a.T == 120 and a.limiting == ("cbf_obstacle", "norm_ax_ay") and a.infeasibility > 0
    eps = 1e-5
    for i in range(sc.theta0.size):
        step = np.zeros(sc.theta0.size)
        step[i] = eps
        plus, minus = (
            assess_theta(sc, sc.theta0 + step, 500),
            assess_theta(sc, sc.theta0 - step, 500),
        )
        assert plus.T == minus.T == 120
        fd = -(plus.infeasibility - minus.infeasibility) / (2 * eps)
        assert abs(a.direction[i] - fd) <= 2e-3 * np.abs(a.direction).max(), (i, fd)


def test_rfggd_makes_the_disc_bounded_double_integrator_feasible():
    """From (p1, p2) = (10, 3), infeasible at step 120: the local method alone climbs to the
    corner p = 1/Δt (149 steps); with 16 global starts RFGGD reaches all 500 steps."""
    cfg = load_config(DI, [*DISC[:2], *START, "adaptation.method=rfggd", "adaptation.starts=16"])
    result = run_experiment(cfg)
    assert result.metrics["time_to_infeasibility"] == 500 and result.metrics["feasible"]


DISC_CONFIG = str(CONFIGS / "double_integrator_disc.yaml")
GROWING = ["controller.input_norm_bounds.0.max=a_max + 0.1*px"]  # a radius that moves with x


@pytest.mark.parametrize("stride", [5, pytest.param(1, marks=pytest.mark.slow)])
def test_the_shipped_disc_config_every_step_against_cvxpy(stride):
    """configs/double_integrator_disc.yaml (two obstacles, ‖a‖ ≤ a_max written as the constant's
    name, so a number) at the adapted θ of its README row: every fifth of 500 steps (every step
    in ``make test-slow``) against cvxpy + Clarabel; both obstacles' rows and the disc are
    active on some steps."""
    sc = build_scenario(load_config(DISC_CONFIG))
    (nb,) = sc.controller.norm_bounds
    assert nb.value == 1.0 and nb.name == "norm_ax_ay"
    theta = sc.theta_from({"p1": 3.535, "p2": 1.101, "k": 1.776})
    roll = rollout(sc, theta, 500)
    assert roll.time_to_infeasibility[0] == 500
    disc = NormCone(np.eye(3)[:2], np.zeros(2), np.zeros(3), 1.0)
    compared = 0
    for k in range(0, 500, stride):
        t, x = roll.t[k], roll.x[k]
        G, h, _, _ = sc.controller.generic_step_data(t, x, theta[None])
        ref = reference_solution(RowProblem(sc.controller.P(), sc.controller.q(t, x)[0], G[0],
                                            h[0], [disc]))  # fmt: skip
        if ref.refined:
            np.testing.assert_allclose(roll.z[k, 0], ref.z, atol=1e-7, err_msg=f"step {k}")
            compared += 1
    assert compared >= 0.9 * 500 / stride
    assert roll.active[:, 0, 0].any() and roll.active[:, 0, 1].any()
    assert (np.linalg.norm(roll.z[:, 0, :2], axis=1) > 1.0 - 1e-6).sum() >= 20


def test_gradients_of_a_shipped_disc_step_against_cvxpylayers():
    """A step of configs/double_integrator_disc.yaml at its adapted θ where the disc and an
    obstacle row are active: ∂(wᵀz)/∂ every datum by rfggd and by cvxpylayers."""
    sc = build_scenario(load_config(DISC_CONFIG))
    theta = sc.theta_from({"p1": 3.535, "p2": 1.101, "k": 1.776})
    roll = rollout(sc, theta, 500)
    norm = np.linalg.norm(roll.z[:, 0, :2], axis=1)
    k = int(np.flatnonzero((norm > 1.0 - 1e-6) & roll.active[:, 0, :2].any(1))[0])
    G, h, _, _ = sc.controller.generic_step_data(roll.t[k], roll.x[k], theta[None])
    disc = NormCone(np.eye(3)[:2], np.zeros(2), np.zeros(3), 1.0)
    prob = RowProblem(sc.controller.P(), sc.controller.q(roll.t[k], roll.x[k])[0], G[0], h[0],
                      [disc])  # fmt: skip
    assert check_against_cvxpylayers(prob, np.array([0.7, -1.0, 0.2])) > 0.0


def test_a_radius_that_moves_with_the_state():
    """max: a_max + 0.1 px (an expression in x): the bound at every step is the radius at that
    step's state; rollout sensitivities (the cone's data now move with x) against central
    differences; validate prints the expression."""
    # at θ = 1 (at the adapted θ the closed loop chatters, ‖a‖ between 0.44 and 1 from step to
    # step, and its sensitivities double every step: differences and derivatives both blow up)
    smooth = ["controller.params={p1: 1, p2: 1, k: 1}", "adaptation.method=none"]
    sc = build_scenario(load_config(DISC_CONFIG, [*GROWING, *smooth]))
    (nb,) = sc.controller.norm_bounds
    assert callable(nb.value)
    T = 200
    roll = rollout(sc, sc.theta0, T)
    radius = 1.0 + 0.1 * roll.x[:T, 0, 0]
    norm = np.linalg.norm(roll.z[:, 0, :2], axis=1)
    assert (norm <= radius + 1e-9).all() and (norm > radius - 1e-6).sum() >= 5
    assert (radius > 1.05).any()
    check_rollout_jacobians(sc, roll, eps=1e-6, parts=("x",))
    res = runner.invoke(app, ["validate", DISC_CONFIG, "--set", GROWING[0]])
    assert "# cone norm_ax_ay: ‖(ax, ay)‖₂ ≤ a_max + 0.1*px  (controller.input_norm_bounds.0: " \
           "a second-order cone of size 3; the controller is an SOCP)" in res.output  # fmt: skip


def test_the_case2_direction_with_a_moving_radius_is_minus_the_gradient():
    """The ACC (configs/acc_robust.yaml, its barrier plain) with |u| ≤ 0.9 + 0.01 v as a norm
    bound instead of its box: at the failing step the cone's slack t adds t ∇θc (through v_T)
    to c = −∇θI. Its rows' G do not depend on θ, so c is exact: against central differences
    of I to 1e-4, where leaving the term out is 1 % off."""
    from rfggd_cli.adapt.cone_slacks import cone_direction

    sets = ["system.barriers.0.robust=null", "controller.input_bounds={}",
            "controller.input_norm_bounds=[{inputs: [u], max: '0.9 + 0.01*v'}]"]  # fmt: skip
    sc = build_scenario(load_config(str(CONFIGS / "acc_robust.yaml"), sets))
    assert not sc.controller.robust and callable(sc.controller.norm_bounds[0].value)
    a = differentiate(sc, assess_theta(sc, sc.theta0, 1000))
    assert a.T == 300 and a.limiting == ("cbf_headway", "norm_u") and a.cone_slacks[0] > 0.01
    term = cone_direction(sc.controller, float(a.roll.t[a.T]), a.roll.x[a.T, 0],
                          a.jac.d_x[a.T], a.slack_z, a.weights, a.cone_slacks)  # fmt: skip
    eps = 1e-6
    for i in range(sc.theta0.size):
        step = np.zeros(sc.theta0.size)
        step[i] = eps
        plus, minus = assess_theta(sc, sc.theta0 + step, 1000), assess_theta(sc, sc.theta0 - step,
                                                                            1000)  # fmt: skip
        assert plus.T == minus.T == a.T
        fd = -(plus.infeasibility - minus.infeasibility) / (2 * eps)
        assert a.direction[i] == pytest.approx(fd, rel=1e-4), i
        assert abs(a.direction[i] - term[i] - fd) > 1e-2 * abs(fd), i


def test_a_radius_expression_is_for_expression_systems_only():
    sets = ["--set", "controller.input_norm_bounds=[{inputs: [u], max: 'b'}]"]
    res = runner.invoke(app, ["validate", str(CONFIGS / "car.yaml"), *sets])
    assert res.exit_code == 2
    assert res.output.splitlines() == [
        "error: controller.input_norm_bounds.0.max: expected a number (expressions in t and x "
        "are for expression systems, `scenario: system`)"
    ]


@pytest.mark.slow
def test_rfggd_makes_the_shipped_disc_config_feasible():
    """As shipped: from (p1, p2) = (10, 3), infeasible at step 120, to all 500 steps."""
    result = run_experiment(load_config(DISC_CONFIG))
    assert result.metrics["initial_time_to_infeasibility"] == 120
    assert result.metrics["time_to_infeasibility"] == 500 and result.metrics["feasible"]


def test_the_controller_names_the_cone_among_the_limiting_rows():
    """At the disc double integrator's failing step (θ₀ = (10, 3), step 120) a user's loop sees
    the SOCP infeasible, the obstacle row and the disc limiting, with the assessment's slacks."""
    cfg = load_config(DISC_CONFIG, ["adaptation.method=none"])
    sc = build_scenario(cfg)
    roll = rollout(sc, sc.theta0, 500)
    T = int(roll.time_to_infeasibility[0])
    assert T == 120
    u, info = Controller.from_config(cfg)(roll.t[T], roll.x[T, 0])
    assert np.isnan(u).all() and info.status.label == "infeasible"
    a = assess_theta(sc, sc.theta0, 500)
    assert info.limiting == a.limiting == ("cbf_obstacle", "norm_ax_ay")
    assert info.min_slacks["cbf_obstacle"] == pytest.approx(a.slacks[0], abs=1e-12)
    assert info.min_slacks["norm_ax_ay"] == pytest.approx(a.cone_slacks[0], abs=1e-12)

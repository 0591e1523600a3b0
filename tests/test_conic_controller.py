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
from rfggd_cli.sensitivity import rollout_jacobians
from rfggd_cli.socp import NormCone
from tests.paths import CONFIGS
from tests.socp.problems import RowProblem, reference_solution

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
         "error: controller.input_norm_bounds.0.max: must be > 0, got integer 0"),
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
    T, eps = 200, 1e-6
    roll = rollout(sc, sc.theta0, T)
    assert (np.linalg.norm(roll.z[:, 0, :2], axis=1) > 1.0 - 1e-6).sum() >= 5
    jac = rollout_jacobians(sc, roll)
    assert jac.T == T
    for i in range(sc.theta0.size):
        step = np.zeros(sc.theta0.size)
        step[i] = eps
        plus, minus = rollout(sc, sc.theta0 + step, T), rollout(sc, sc.theta0 - step, T)
        fd_x = (plus.x[:, 0] - minus.x[:, 0]) / (2 * eps)
        fd_e = (plus.margins[:, 0] - minus.margins[:, 0]) / (2 * eps)
        fd_r = (plus.rewards[:, 0].sum() - minus.rewards[:, 0].sum()) / (2 * eps)
        assert np.abs(jac.d_x[..., i] - fd_x).max() <= 1e-5 * (1 + np.abs(fd_x).max()), i
        assert np.abs(jac.d_margins[..., i] - fd_e).max() <= 1e-5 * (1 + np.abs(fd_e).max()), i
        assert abs(jac.d_reward[i] - fd_r) <= 1e-5 * (1 + abs(fd_r)), i


START = ["controller.params.p1=10", "controller.params.p2=3"]  # infeasible at step 120


def test_the_case2_direction_with_the_disc_is_minus_the_gradient_of_the_infeasibility():
    """I = ½(Σ s_j² + t²) with the disc's slack t; c = −∇θI by the envelope theorem, against
    central differences of I at the failing step 120 (which does not move)."""
    sc = build_scenario(load_config(DI, [*DISC, *START]))
    a = differentiate(sc, assess_theta(sc, sc.theta0, 500))
    assert a.T == 120 and a.limiting == ("cbf_obstacle",) and a.infeasibility > 0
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

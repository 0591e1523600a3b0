"""Case 2 when input bounds take part in the conflict: slacks, limiting rows and the direction
against the closed form of rfggd_cli.adapt.assess, and against finite differences of I(θ)."""

from __future__ import annotations

import numpy as np
import pytest

from rfggd_cli.adapt.assess import assess_and_differentiate, case2_direction, minimum_slacks
from rfggd_cli.config import load_config
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.scenarios.car import car_scenario
from tests.paths import CONFIGS


def conflict(a: float, b: float, ubar: float):
    """Rows −a u ≤ b (a barrier asking for u ≥ −b/a) and u ≤ ū (a bound), z = (u,)."""
    return np.array([[-a], [1.0]]), np.array([b, ubar])


@pytest.mark.parametrize(
    ("a", "b", "ubar"), [(1.0, -2.0, 1.0), (0.25, -0.9, 3.0), (40.0, -90.0, 2.0)]
)
def test_slacks_of_a_barrier_against_a_bound_match_the_closed_form(a, b, ubar):
    """Normalised rows: −u ≤ b/a and u ≤ ū conflict by v = −b/a − ū > 0; the minimiser splits
    it evenly: u* = (ū − b/a)/2, ŝ₁ = ŝ₂ = v/2, and the direction weight of the barrier row is
    w₁ = ŝ₁/a (its row norm is a)."""
    G, C1 = conflict(a, b, ubar)
    v = -b / a - ubar
    assert v > 0
    slacks, weights, z = minimum_slacks(G, C1, n_u=1)
    np.testing.assert_allclose(slacks, [v / 2, v / 2], rtol=1e-9)
    np.testing.assert_allclose(weights, [v / (2 * a), v / 2], rtol=1e-9)
    np.testing.assert_allclose(z, [(ubar - b / a) / 2], rtol=1e-9, atol=1e-12)


def test_direction_is_minus_the_gradient_of_the_infeasibility():
    """b(θ) = θ₀ − 3 θ₁ with a constant gain: c = Σ w_j ∇C1_j equals −∇θ ½Σŝ², checked by
    central differences of the re-solved slack problem; the bound row (∇C1 = 0) adds nothing."""
    a, ubar = 2.0, 1.0

    def infeasibility(theta):
        G, C1 = conflict(a, theta[0] - 3 * theta[1], ubar)
        s, _, _ = minimum_slacks(G, C1, n_u=1)
        return 0.5 * s @ s

    theta = np.array([-4.0, 0.5])
    G, C1 = conflict(a, theta[0] - 3 * theta[1], ubar)
    _, w, z = minimum_slacks(G, C1, n_u=1)
    d_C1 = np.array([[1.0, -3.0], [0.0, 0.0]])
    c = case2_direction(w, d_C1, np.zeros((2, 1, 2)), z)
    eps = 1e-6
    fd = [
        (infeasibility(theta + e) - infeasibility(theta - e)) / (2 * eps) for e in np.eye(2) * eps
    ]
    np.testing.assert_allclose(c, -np.array(fd), rtol=1e-6)
    assert c[0] > 0 > c[1]  # raise b: relax the barrier so that it fits under the bound


def test_a_state_dependent_gain_adds_the_g_term():
    """Rows −a(θ) u ≤ b and u ≤ ū: c = w₁(∇b + u*∇a) (module docstring of adapt.assess)."""
    G, C1 = conflict(2.0, -6.0, 1.0)
    _, w, z = minimum_slacks(G, C1, n_u=1)
    d_C1 = np.array([[0.0, 1.0], [0.0, 0.0]])  # ∂b/∂θ = (0, 1)
    d_G = np.array([[[-1.0, 0.0]], [[0.0, 0.0]]])  # ∂(−a)/∂θ = (−1, 0)
    c = case2_direction(w, d_C1, d_G, z)
    np.testing.assert_allclose(c, w[0] * np.array([z[0] * 1.0, 1.0]), rtol=1e-12)
    paper = case2_direction(w, d_C1)
    np.testing.assert_allclose(paper, [0.0, w[0]], rtol=1e-12)


def test_clf_rows_never_limit_and_get_the_least_slack_that_satisfies_them():
    """z = (u, δ): a CLF row u − δ ≤ −5 beside a conflict on u: s_CLF = 0, δ* = u* + 5."""
    G = np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, -1.0]])
    C1 = np.array([-2.0, 1.0, -5.0])
    s, _, z = minimum_slacks(G, C1, n_u=1)
    np.testing.assert_allclose(s, [0.5, 0.5, 0.0], rtol=1e-9)
    np.testing.assert_allclose(z, [1.5, 6.5], rtol=1e-9)


def test_the_bounded_car_fails_on_the_rear_barrier_against_the_speed_bound():
    """|u| ≤ 0.5: the car cannot outrun the rear vehicle (speed 1); at the failing step the rear
    barrier asks for u ≥ 1 − a h₁ > 0.5, so the limiting rows are cbf_h1 and u_max, and the
    direction raises a (the rear rate) — the only way to make room under the bound."""
    sc = car_scenario(input_bounds={"u": (-0.5, 0.5)})
    a = assess_and_differentiate(sc, np.array([3.0, 1.0]), 150)
    assert a.case == 2 and a.limiting == ("cbf_h1", "u_max")
    assert a.direction[0] > 0 and a.direction[0] > abs(a.direction[1])


def test_the_acc_at_alpha_5_fails_on_the_headway_barrier_against_the_braking_limit():
    sc = build_scenario(load_config(CONFIGS / "acc.yaml", ["controller.params.alpha=5"]))
    a = assess_and_differentiate(sc, sc.theta0, 1000)
    assert 290 < a.T < 320
    assert a.limiting == ("cbf_headway", "u_min")
    # normalised slacks: the violation is shared evenly, in newtons
    s = dict(zip(sc.controller.row_names, a.slacks, strict=True))
    assert s["cbf_headway"] == pytest.approx(s["u_min"], rel=1e-6) and s["u_min"] > 0

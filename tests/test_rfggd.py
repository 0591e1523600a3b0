"""RFGGD: both cases of the update, verification and backtracking, the car reproduction targets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rfggd_cli.adapt import RFGGD, AdaptSettings
from rfggd_cli.adapt.assess import assess_and_differentiate, assess_theta, better
from rfggd_cli.adapt.lp import linearised_rows
from rfggd_cli.scenarios.car import car_scenario
from tests.car_recursion import car_time_to_infeasibility
from tests.scenarios_for_tests import obstacles_2d


def accepted_path(res):
    return [c for c in res.history if c.accepted]


def per_iteration_tti(res):
    out = [res.initial_time_to_infeasibility]
    for it in range(1, res.iterations + 1):
        acc = [c.time_to_infeasibility for c in res.history if c.iteration == it and c.accepted]
        out.append(acc[-1] if acc else out[-1])
    return out


@pytest.mark.parametrize(
    ("x0", "theta", "expected"),
    [
        (0.5, (3.0, 1.0), [91, 131, 138, 141, 142, 142, 142]),
        (0.1, (0.2, 4.5), [43, 102, 130, 138, 141, 142, 142, 142]),
    ],
)
def test_car_reaches_the_physical_limit_in_4_and_5_iterations(x0, theta, expected):
    sc = car_scenario(x0=x0)
    res = RFGGD(sc, 150, AdaptSettings(iterations=20)).run(np.array(theta))
    tti = per_iteration_tti(res)
    assert tti == expected  # the README's reproduction table (tests/test_reproduction.py)
    assert res.final_time_to_infeasibility == 142
    assert tti.index(142) == (4 if x0 == 0.5 else 5)
    assert all(b >= a for a, b in itertools.pairwise(tti))  # never decreases
    # verified, not linearised: the final θ really gives 142 (independent closed form)
    a, b = res.theta
    assert car_time_to_infeasibility(a, b, x0=x0) == 142
    assert np.all(res.theta >= 0) and np.all(res.theta <= 100 + 1e-9)


def test_case2_direction_ascends_limiting_c1_within_linearised_feasible_set():
    sc = car_scenario()
    theta = np.array([3.0, 1.0])
    a = assess_and_differentiate(sc, theta, 150)
    assert a.case == 2 and a.T == 91
    assert a.slacks is not None and (a.slacks > 0).any()
    opt = RFGGD(sc, 150, AdaptSettings())
    d = opt.direction(a, 5.0)
    assert np.abs(d).max() <= 5.0 + 1e-9
    # first-order increase of Σ s_j C1_j and of the C1 of each limiting constraint
    assert a.direction @ d > 0
    assert (a.jac.d_C1_fail[a.slacks > 0] @ d > 0).any()
    A, b = linearised_rows(a.jac.margins, a.jac.d_margins)
    assert A.shape[0] > 0
    assert (A @ d <= b + 1e-7).all()  # the linearised margins stay ≥ 0 for t ≤ T


def test_case2_from_infeasible_first_step():
    """T = 0: no feasible prefix, the LP has only the trust region and the bounds."""
    sc = car_scenario()
    theta = np.array([0.1, 0.1])
    a = assess_and_differentiate(sc, theta, 150)
    assert a.T == 0 and a.case == 2
    assert a.jac.d_margins.shape[0] == 0
    res = RFGGD(sc, 150, AdaptSettings(iterations=3)).run(theta)
    first = accepted_path(res)[1]
    assert first.time_to_infeasibility > 0
    np.testing.assert_allclose(first.theta - theta, [5.0, 5.0], atol=1e-6)  # the box corner


def test_rejected_candidates_shrink_the_radius_and_are_recorded():
    sc = car_scenario(x0=0.1)
    res = RFGGD(sc, 150, AdaptSettings(iterations=20)).run(np.array([0.2, 4.5]))
    rejected = [c for c in res.history if not c.accepted and c.iteration > 0]
    assert rejected, "this start must trigger a rejection (the full step loses feasibility)"
    first = rejected[0]
    assert first.time_to_infeasibility < 43  # a plain linearised step would have been worse
    retry = next(c for c in res.history if c.iteration == first.iteration and c.candidate == 2)
    assert retry.trust_radius == pytest.approx(first.trust_radius * 0.5)
    assert retry.accepted and retry.time_to_infeasibility > 43


def test_case1_reward_never_drops_and_feasibility_kept():
    sc = obstacles_2d()
    res = RFGGD(sc, 120, AdaptSettings(iterations=6, trust_radius=0.5)).run(sc.theta0)
    acc = accepted_path(res)
    assert all(c.case == 1 and c.time_to_infeasibility == 120 for c in acc)
    rewards = [c.reward_sum for c in acc]
    assert all(b >= a for a, b in itertools.pairwise(rewards))
    assert rewards[-1] > rewards[0] + 10.0


def test_feasible_without_reward_stops_at_once():
    sc = car_scenario()
    res = RFGGD(sc, 50, AdaptSettings(iterations=10)).run(np.array([3.0, 1.0]))
    assert res.iterations == 0 and "no reward" in res.stop_reason


@pytest.mark.parametrize(
    ("variant", "after_5_10_20"), [("paper", (131, 136, 139)), ("unconstrained", (129, 135, 139))]
)
def test_baselines_run_all_iterations_without_verification(variant, after_5_10_20):
    sc = car_scenario()
    res = RFGGD(sc, 150, AdaptSettings(variant=variant, iterations=20)).run(np.array([3.0, 1.0]))
    assert res.iterations == 20 and len(res.history) == 21
    assert all(c.accepted for c in res.history)
    tti = per_iteration_tti(res)
    assert (tti[5], tti[10], tti[20]) == after_5_10_20  # improves, but not to the limit 142
    assert res.final_time_to_infeasibility == after_5_10_20[-1]
    steps = np.diff(np.array([c.theta for c in res.history]), axis=0)
    assert np.abs(steps).max() <= 0.01 * 100 + 1e-9  # β · box


def test_a_numerical_fault_is_never_scored_as_an_improvement():
    sc = car_scenario()
    fault = assess_theta(sc, np.array([3.0, 1.0]), 150, x0=np.array([np.nan]))
    assert fault.T == 0 and fault.infeasibility == float("inf")
    infeasible_at_0 = assess_theta(sc, np.array([0.1, 0.1]), 150)
    assert infeasible_at_0.T == 0 and 0 < infeasible_at_0.infeasibility < float("inf")
    assert not better(fault, infeasible_at_0, 150)

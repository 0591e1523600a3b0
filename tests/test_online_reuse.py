"""Online look-aheads shifted by one control step are the fresh look-aheads, bit for bit, and
reusing them changes nothing in an online run but its cost."""

from __future__ import annotations

import numpy as np
import pytest

import rfggd_cli.online as online
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.closed_loop import rollout, shift_lookahead
from rfggd_cli.config import load_config
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

FIELDS = ("t", "x", "z", "lam", "active", "margins", "C1", "G", "rewards", "status",
          "time_to_infeasibility", "theta")  # fmt: skip


def lf(*sets):
    return build_scenario(load_config(CONFIGS / "leader_follower.yaml", list(sets)))


def assert_same(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


@pytest.mark.parametrize(
    "sets, k0, feasible",
    [
        ((), 37, True),  # feasible throughout: one new step at the end
        (("controller.input_bounds={v: [-4, 4], omega: [-4, 4]}",), 0, False),  # fails at 6
    ],
)
def test_a_shifted_lookahead_is_the_next_lookahead_bit_for_bit(sets, k0, feasible):
    scenario = lf(*sets)
    H = 20
    start = rollout(scenario, scenario.theta0, k0 + 1).x[-1, 0] if k0 else scenario.x0
    thetas = np.stack([scenario.theta0 * 1.3, scenario.theta0, scenario.theta0 * 0.7])
    ahead = rollout(scenario, thetas, H, x0=start, k0=k0)
    assert bool(ahead.feasible[1]) == feasible
    shifted = shift_lookahead(scenario, ahead, 1, k0)
    fresh = rollout(scenario, scenario.theta0, H, x0=ahead.x[1, 1], k0=k0 + 1)
    assert_same(shifted, fresh)


def test_nothing_to_shift_when_the_first_step_fails():
    scenario = lf("controller.input_bounds={v: [-4, 4], omega: [-4, 4]}")
    late = rollout(scenario, scenario.theta0, 6).x[-1, 0]  # the state where step 6 fails
    ahead = rollout(scenario, scenario.theta0, 10, x0=late, k0=6)
    assert ahead.time_to_infeasibility[0] == 0
    assert shift_lookahead(scenario, ahead, 0, 6) is None


@pytest.mark.parametrize("variant", ["verified", "paper"])
def test_reuse_changes_nothing_but_the_work(monkeypatch, variant):
    scenario = lf()
    settings = AdaptSettings(trust_radius=0.05, trust_radius_max=1.0, variant=variant)
    reused = online.run_online(scenario, 80, 10, settings)
    monkeypatch.setattr(online, "shift_lookahead", lambda *a, **k: None)
    fresh = online.run_online(scenario, 80, 10, settings)
    assert np.array_equal(reused.theta_path, fresh.theta_path)
    assert np.array_equal(reused.roll.x, fresh.roll.x, equal_nan=True)
    assert (reused.accepted, reused.rejected) == (fresh.accepted, fresh.rejected)
    assert fresh.reused_lookaheads == 0
    if variant == "verified":  # every θ it applies was rolled out from the current state
        assert reused.reused_lookaheads > 0
        assert reused.rollouts < fresh.rollouts
    else:  # an unverified update changes θ without rolling it out: nothing to reuse
        assert reused.reused_lookaheads == 0

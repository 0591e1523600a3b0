"""The compiled batch rows of expression systems (rfggd_cli.control.batch_rows), the step data
of their rollouts and sensitivities, against the generic NumPy code
(CBFCLFQP.generic_step_data) on every shipped expression config at random states, times and θ:
equal to the bit where the expressions are rational, to 1e-13 of the largest entry otherwise;
rollouts bit for bit the generic ones; complex-step Jacobians and rollout sensitivities to
1e-13 of the largest entry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rfggd_cli.closed_loop import rollout
from rfggd_cli.complex_step import jacobians
from rfggd_cli.config import load_config
from rfggd_cli.control.batch_rows import BatchRows
from rfggd_cli.control.scenario import with_margin
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.sensitivity import rollout_jacobians
from tests.control.test_fast_rows import RATIONAL, REL, SINK, SYSTEMS
from tests.paths import CONFIGS


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("RFGGD_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fast_rows"))


def random_batch(scenario, B: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    x0, th0 = scenario.x0, scenario.theta0
    x = x0 * rng.uniform(0.5, 1.5, (B, x0.size)) + rng.normal(size=(B, x0.size))
    theta = th0 * rng.uniform(0.1, 3.0, (B, th0.size))
    return float(rng.uniform(0.0, 10.0)), x, theta


def compare(scenario, B: int = 200, seed: int = 0) -> tuple[bool, float]:
    """(every output equal to the bit, the largest error / the largest entry of its array)."""
    ctrl = scenario.controller
    assert isinstance(ctrl.compiled, BatchRows)
    t, x, theta = random_batch(scenario, B, seed)
    mine = ctrl.compiled(ctrl, t, x, theta)
    assert mine is not None
    exact, worst = True, 0.0
    for a, b in zip(mine, ctrl.generic_step_data(t, x, theta), strict=True):
        b = np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype == np.float64
        exact &= np.array_equal(a, b)
        scale = max(1.0, float(np.abs(b).max(initial=0.0)))
        worst = max(worst, float(np.abs(a - b).max(initial=0.0)) / scale)
    return exact, worst


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_batch_rows_are_the_generic_rows(name):
    exact, worst = compare(build_scenario(load_config(CONFIGS / name)))
    assert worst <= REL
    if name in RATIONAL:
        assert exact


def test_every_function_of_the_expression_language(tmp_path):
    path = tmp_path / "sink.yaml"
    path.write_text(SINK, encoding="utf-8")
    _, worst = compare(build_scenario(load_config(path)))
    assert worst <= REL


@pytest.mark.parametrize("tune", [False, True])
def test_a_robustness_margin_per_row(tune):
    """ε a constant, or θ's last entry, which differs from row to row of the batch."""
    sc = with_margin(build_scenario(load_config(CONFIGS / "double_integrator.yaml")), 0.3,
                     tune, 1.0)  # fmt: skip
    assert compare(sc, B=50)[0]


@pytest.mark.parametrize("name, sets", [
    ("acc.yaml", ["controller.params.alpha=5"]),
    ("double_integrator.yaml", ["controller.params.p1=10", "controller.params.p2=3"]),
    ("car_system.yaml", []),
])  # fmt: skip
def test_rollouts_with_the_batch_rows_are_the_generic_rollouts_bit_for_bit(name, sets):
    sc = build_scenario(load_config(CONFIGS / name, sets))
    generic = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, compiled=None))
    thetas = sc.theta0 * np.array([[1.0], [0.5], [2.0]])
    a, b = rollout(sc, thetas, 400), rollout(generic, thetas, 400)
    assert sc.controller.compiled._parts(sc.controller) is not None  # the hook served
    for field in ("x", "z", "lam", "margins", "C1", "G", "rewards", "status",
                  "time_to_infeasibility"):  # fmt: skip
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field


def test_what_the_batch_rows_do_not_take_goes_to_the_generic_code():
    torch = pytest.importorskip("torch")  # the torch extra: part of make test's install
    sc = build_scenario(load_config(CONFIGS / "acc.yaml"))
    ctrl = sc.controller
    t, x, theta = random_batch(sc, 4)
    hook = ctrl.compiled
    assert hook(ctrl, np.array([t] * 4), x, theta) is None  # a time per row, real arrays
    assert hook(ctrl, t, x[0], theta[0]) is None  # one unbatched state
    assert hook(ctrl, t, x.astype(np.float32), theta) is None
    assert hook(ctrl, t + 0j, x + 0j, theta[:3] + 0j) is None  # batches that disagree
    assert hook(ctrl, t, torch.tensor(x), torch.tensor(theta)) is None


def complex_step_jacobians(scenario, ctrl, B=40, seed=1):
    """∂(G, h_G)/∂(x, θ) at random points by complex step through ``ctrl.constraints``."""
    _, x, theta = random_batch(scenario, B, seed)
    ts = np.random.default_rng(seed).uniform(0.0, 10.0, B)  # a time per point
    return jacobians(lambda t_, x_, th_: ctrl.constraints(t_, x_, th_), (ts, x, theta), (1, 2))


@pytest.mark.parametrize("name", SYSTEMS)
def test_complex_batch_rows_give_the_generic_jacobians(name):
    """The complex variant (complex-safe abs, sign, atan2; a time per row) under the complex
    step of the sensitivities: the generic code's Jacobians to 1e-13 of the largest entry."""
    sc = build_scenario(load_config(CONFIGS / name))
    plain = dataclasses.replace(sc.controller, compiled=None)
    mine, ref = complex_step_jacobians(sc, sc.controller), complex_step_jacobians(sc, plain)
    assert sc.controller.compiled._parts(sc.controller, "complex") is not None  # it served
    for a, b in zip(mine, ref, strict=True):
        assert a.shape == b.shape
        assert np.abs(a - b).max() <= REL * max(1.0, np.abs(b).max())


def test_complex_rows_of_every_function_and_a_margin_per_row(tmp_path):
    path = tmp_path / "sink.yaml"
    path.write_text(SINK, encoding="utf-8")
    for sc in (build_scenario(load_config(path)),
               with_margin(build_scenario(load_config(CONFIGS / "double_integrator.yaml")),
                           0.3, True, 1.0)):  # fmt: skip
        plain = dataclasses.replace(sc.controller, compiled=None)
        mine, ref = complex_step_jacobians(sc, sc.controller), complex_step_jacobians(sc, plain)
        for a, b in zip(mine, ref, strict=True):
            assert np.abs(a - b).max() <= REL * max(1.0, np.abs(b).max())


@pytest.mark.parametrize("name", ["acc.yaml", "leader_follower_system.yaml"])
def test_sensitivities_on_the_compiled_rows_are_the_generic_ones(name):
    sc = build_scenario(load_config(CONFIGS / name, ["controller.params.alpha=5"]
                                    if name == "acc.yaml" else []))  # fmt: skip
    plain = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, compiled=None))
    roll = rollout(sc, sc.theta0, 400)
    a, b = rollout_jacobians(sc, roll), rollout_jacobians(plain, roll)
    assert a.T == b.T
    for field in ("d_margins", "d_x", "d_reward"):
        x, y = getattr(a, field), getattr(b, field)
        assert np.abs(x - y).max() <= REL * max(1.0, np.abs(y).max()), field
    if name == "acc.yaml":  # it fails at 303: the failing step's C1 and its derivative too
        assert a.T == 303 and np.abs(a.d_C1_fail - b.d_C1_fail).max() <= REL * max(
            1.0, np.abs(b.d_C1_fail).max()
        )


def test_constants_given_per_sample_keep_the_generic_code():
    sc = build_scenario(load_config(CONFIGS / "acc_uncertain.yaml"))
    dyn = sc.controller.dynamics
    samples = dataclasses.replace(dyn, consts=tuple(np.full(4, c) for c in dyn.consts))
    ctrl = dataclasses.replace(sc.controller, dynamics=samples)
    t, x, theta = random_batch(sc, 4)
    assert ctrl.compiled(ctrl, t, x, theta) is None
    G, h, _, _ = ctrl.step_data(t, x, theta)
    G0, h0, _, _ = sc.controller.step_data(t, x, theta)  # the same constants, compiled
    assert np.array_equal(G, G0) and np.array_equal(h, h0)


def test_a_derived_controller_gets_its_own_rows():
    """dataclasses.replace keeps the hook; the rows follow the controller, not the hook."""
    sc = build_scenario(load_config(CONFIGS / "acc.yaml"))
    t, x, theta = random_batch(sc, 8)
    dyn = sc.controller.dynamics
    lighter = dataclasses.replace(
        sc.controller, dynamics=dataclasses.replace(dyn, consts=(1500.0, *dyn.consts[1:]))
    )
    assert lighter.compiled is sc.controller.compiled
    mine = lighter.step_data(t, x, theta)
    generic = lighter.generic_step_data(t, x, theta)
    assert all(np.array_equal(a, b) for a, b in zip(mine, generic, strict=True))
    assert not np.array_equal(mine[1], sc.controller.step_data(t, x, theta)[1])

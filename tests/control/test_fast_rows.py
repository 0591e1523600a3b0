"""The generated one-state rows (rfggd_cli.control.fast_rows) against the generic NumPy rows
(CBFCLFQP.step_data and q) on every shipped expression system, at random states, times and θ:
equal to the bit where the expressions are rational, to 1e-13 of the largest entry where
NumPy's vectorised sin/cos/pow round differently from libm's (the leader-follower)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rfggd_cli.config import load_config
from rfggd_cli.control.compiled import Compiled
from rfggd_cli.control.fast_rows import fast_rows, generate, load
from rfggd_cli.control.scenario import with_margin
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

RATIONAL = ["acc.yaml", "acc_uncertain.yaml", "acc_filter.yaml", "double_integrator.yaml",
            "car_system.yaml"]  # fmt: skip
SYSTEMS = [*RATIONAL, "leader_follower_system.yaml"]
REL = 1e-13


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("RFGGD_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fast_rows"))


def generic(ctrl, t, x, theta):
    G, h, f, g = ctrl.generic_step_data(t, x[None], theta[None])
    return G[0], h[0], np.asarray(ctrl.q(t, x[None]))[0], f[0], g[0]


def compare(scenario, n=200, seed=0):
    """(every output equal to the bit at every point, largest error / largest entry)."""
    ctrl = scenario.controller
    rows = fast_rows(ctrl)
    assert rows is not None
    rng = np.random.default_rng(seed)
    exact, worst = True, 0.0
    for _ in range(n):
        x = scenario.x0 * rng.uniform(0.5, 1.5, scenario.x0.shape) + rng.normal(
            size=scenario.x0.shape
        )
        theta = scenario.theta0 * rng.uniform(0.1, 3.0, scenario.theta0.shape)
        t = float(rng.uniform(0.0, 10.0))
        for a, b in zip(rows(t, x, theta), generic(ctrl, t, x, theta), strict=True):
            assert a.shape == b.shape
            exact &= np.array_equal(a, b)
            scale = max(1.0, float(np.abs(b).max(initial=0.0)))
            worst = max(worst, float(np.abs(a - b).max(initial=0.0)) / scale)
    return exact, worst


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_generated_rows_are_the_generic_rows(name):
    exact, worst = compare(build_scenario(load_config(CONFIGS / name)))
    assert worst <= REL
    if name in RATIONAL:
        assert exact


@pytest.mark.parametrize("tune", [False, True])
def test_a_robustness_margin_is_taken_as_step_data_takes_it(tune):
    """ε in every CBF row: a constant, or the last entry of θ when adaptation tunes it."""
    sc = with_margin(build_scenario(load_config(CONFIGS / "double_integrator.yaml")), 0.3,
                     tune, 1.0)  # fmt: skip
    exact, _ = compare(sc, n=50)
    assert exact


def test_expression_bounds_and_a_state_dependent_linear_cost_are_rows_too():
    """A bound u ≤ v·M/10 and the cost (u/M − v)², whose l(t, x) depends on the state."""
    sets = ["system.cost=(u/M - v)**2", "controller.input_bounds={u: [-0.3*M*g, v*M/10]}"]
    sc = build_scenario(load_config(CONFIGS / "acc.yaml", sets))
    assert callable(sc.controller.linear_cost)
    exact, _ = compare(sc, n=50)
    assert exact


def test_constants_given_per_sample_keep_the_generic_code():
    sc = build_scenario(load_config(CONFIGS / "acc_uncertain.yaml"))
    spec_swap = dataclasses.replace(
        sc.controller.dynamics, consts=tuple(np.full(3, c) for c in sc.controller.dynamics.consts)
    )
    ctrl = dataclasses.replace(sc.controller, dynamics=spec_swap)
    assert fast_rows(ctrl) is None


def test_a_hand_written_scenario_keeps_the_generic_code():
    for name in ("car.yaml", "leader_follower.yaml"):
        assert fast_rows(build_scenario(load_config(CONFIGS / name)).controller) is None


def test_the_generated_module_is_written_once_and_rewritten_when_changed():
    ctrl = build_scenario(load_config(CONFIGS / "acc.yaml")).controller
    source, _ = generate(ctrl)
    _, path = load(source)
    assert path is not None and path.read_text(encoding="utf-8") == source
    stamp = path.stat().st_mtime_ns
    load(source)
    assert path.stat().st_mtime_ns == stamp  # the same text: not rewritten
    path.write_text(source + "raise SystemExit('not ours')\n", encoding="utf-8")
    _, again = load(source)
    assert again == path and path.read_text(encoding="utf-8") == source


def test_only_arithmetic_of_whitelisted_functions_is_inlined():
    """A compiled function whose source holds anything beyond arithmetic, numbers, names and
    the expression language's functions is refused (the generic code then serves)."""
    from rfggd_cli.control.fast_rows import Unsupported, _Blocks

    def attribute(t, v):
        return [v.real]

    def unknown_call(t, v):
        return [print(v)]

    def keyword(t, v):
        return [sin(v, out=v)]  # noqa: F821

    for fn in (attribute, unknown_call, keyword):
        with pytest.raises(Unsupported):
            _Blocks(1, 0).add(Compiled(fn, 1, 0), (), 1)

    def fine(t, v):
        x0 = v**3
        return [sin(x0) + 2 * v**2 - 1 / 3]  # noqa: F821

    (out,) = _Blocks(1, 0).add(Compiled(fine, 1, 0), (), 1)
    assert out.startswith("o")


SINK = """
scenario: system
dt: 0.01
steps: 100
system:
  name: sink
  states: [a, b, c]
  inputs: [u1, u2]
  constants: {k1: 2.5, k2: 0.3, big: 1.0e10, r: 0.7}
  x0: [0.4, -0.3, 1.2]
  f:
    - "sin(a)*cos(b) + k2*abs(c)"
    - "atan2(b, a + 2) - tanh(c)"
    - "exp(-a**2) + log(1 + c**2) + sqrt(1 + b**2)"
  g: [["1 + 0.1*a**3", "0"], ["0", "1/(1 + b**2)"], ["tan(0.1*c)", "k2"]]
  barriers:
    - {name: ring, h: "r**2 - a**2 - b**2 + 0.01*abs(c)**3", rate: p1, class_k: cubic}
    - {name: lin, h: "2 + c - t/10", rate: q1}
    - {name: hi, h: "4 - a", rate: p2}
  clfs:
    - {name: goal, V: "(a - 0.1)**2 + (b + 0.2)**2 + c**4/big", rate: kv, slack_weight: 3.0}
    - {name: goal2, V: "(c - 1)**2", rate: kw, slack_weight: 0.5}
  cost: "u1**2 + 0.5*u2**2 + u1*u2 + (a - k1)*u1 + sin(t)*u2"
controller:
  params: {p2: 1.0, p1: 1.0, q1: 1.0, kv: 1.0, kw: 0.5}
  input_bounds: {u1: ["-3 - abs(a)", "3 + t/100"], u2: [-2.0, 2.0]}
adaptation: {method: rfggd, iterations: 2}
"""


def test_every_function_of_the_expression_language_and_a_cubic_class_k(tmp_path):
    """sin, cos, tan, exp, log, sqrt, abs, tanh, atan2, cubes, two CLFs, a cubic class-K
    function, expression bounds in t and x and a cost with a state- and time-dependent linear
    part, one system: to 1e-13 of the largest entry (the transcendental functions round as
    NumPy's SIMD loops do, or within an ulp of them)."""
    path = tmp_path / "sink.yaml"
    path.write_text(SINK, encoding="utf-8")
    _, worst = compare(build_scenario(load_config(path)), n=200)
    assert worst <= REL

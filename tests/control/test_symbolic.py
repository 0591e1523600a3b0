"""Expression systems: complex-safe compilation, relative degrees, derived rows vs hand-derived."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from rfggd_cli.complex_step import H, jacobians
from rfggd_cli.config import load_config, parse_config
from rfggd_cli.control.compiled import compile_exprs
from rfggd_cli.errors import ConfigError
from rfggd_cli.expressions import FUNCTIONS
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

a, b = sympy.symbols("a b", real=True)
t = sympy.Symbol("t", real=True)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_every_whitelisted_function_has_exact_complex_step_derivatives(name):
    """The compiled function's complex-step derivative equals central finite differences (and
    sympy's derivative), at points on both sides of the kinks of abs and of atan2's axes."""
    expr = FUNCTIONS[name](b, a) if name == "atan2" else FUNCTIONS[name](a)
    fn = compile_exprs([expr * (1 + b**2)], t, [a, b], [], [])
    points = np.array([[0.7, 0.3], [-0.4, 1.2], [1.3, -0.8], [-1.1, -0.6]])
    if name in ("log", "sqrt"):
        points = np.abs(points)
    ref = compile_exprs([sympy.diff(expr * (1 + b**2), a), sympy.diff(expr * (1 + b**2), b)],
                        t, [a, b], [], [])  # fmt: skip
    (J,) = jacobians(lambda tt, x: fn(tt, x)[0], (np.zeros(len(points)), points), (1,))
    eps = 1e-6
    for k, p in enumerate(points):
        for j in range(2):
            e = np.zeros(2)
            e[j] = eps
            fd = (fn(0.0, (p + e)[None])[0] - fn(0.0, (p - e)[None])[0]) / (2 * eps)
            assert J[k, j] == pytest.approx(float(fd[0]), rel=1e-7, abs=1e-8), (name, p, j)
            assert J[k, j] == pytest.approx(float(ref(0.0, p[None])[j][0]), rel=1e-12)
    assert H < 1e-20  # a true complex step, not a finite difference in disguise


def system(controller=None, **block):
    """A config of an expression system (a 1-D integrator ẋ = u with h = 1 − x by default);
    every rate the barriers name gets the value 1 unless ``controller`` sets it."""
    base = {
        "states": ["x"],
        "inputs": ["u"],
        "x0": [0.5],
        "f": ["0"],
        "g": [["1"]],
        "barriers": [{"name": "h", "h": "1 - x", "rate": "a"}],
        **block,
    }
    controller = dict(controller or {})
    rates = [r for bar in base["barriers"] for r in np.atleast_1d(bar["rate"]).tolist()]
    controller["params"] = {r: 1.0 for r in rates} | controller.get("params", {})
    return {"scenario": "system", "dt": 0.01, "steps": 10, "system": base, "controller": controller}


def test_relative_degree_of_an_integrator_chain_and_its_hocbf_rows():
    """ẋ₁ = x₂, ẋ₂ = x₃, ẋ₃ = u with h = 1 − x₁: relative degree 3, rates p1, p2, p3.
    By hand: ψ₁ = −x₂ + p1(1 − x₁), ψ₂ = −x₃ − p1 x₂ + p2 ψ₁; row ψ̇₂ + p3 ψ₂ ≥ 0 with
    ψ̇₂ = −u − p1 x₃ + p2(−x₃ − p1 x₂), i.e. G = [1], h_G = −p1 x₃ − p2(x₃ + p1 x₂) + p3 ψ₂."""
    cfg = parse_config(system(
        states=["x1", "x2", "x3"], x0=[0.1, 0.2, 0.3], f=["x2", "x3", "0"], g=[["0"], ["0"], ["1"]],
        barriers=[{"name": "h", "h": "1 - x1", "rate": ["p1", "p2", "p3"]}],
        controller={"params": {"p1": 2.0, "p2": 3.0, "p3": 5.0}},
    ))  # fmt: skip
    sc = build_scenario(cfg)
    (cert,) = sc.controller.barriers
    assert cert.relative_degree == 3 and cert.params == ("p1", "p2", "p3")
    x = np.array([[0.1, 0.2, 0.3], [-0.5, 0.4, -1.0]])
    theta = np.array([[2.0, 3.0, 5.0]] * 2)
    G, h = sc.controller.constraints(0.0, x, theta)
    p1, p2, p3 = 2.0, 3.0, 5.0
    x1, x2, x3 = x.T
    psi1 = -x2 + p1 * (1 - x1)
    psi2 = -x3 - p1 * x2 + p2 * psi1
    np.testing.assert_allclose(G[:, 0, 0], 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(h[:, 0], -p1 * x3 - p2 * (x3 + p1 * x2) + p3 * psi2, rtol=1e-14)


def test_a_barrier_the_input_never_reaches_is_refused_naming_it():
    data = system(states=["x", "y"], x0=[0.0, 0.0], f=["0", "0"], g=[["0"], ["1"]],
                  barriers=[{"name": "h", "h": "1 - x", "rate": "a"}])  # fmt: skip
    with pytest.raises(ConfigError, match=r"system\.barriers\.0\.h: no input appears"):
        parse_config(data)


def test_a_wrong_number_of_rates_names_the_degree():
    data = system(states=["x", "v"], x0=[0.0, 0.0], f=["v", "0"], g=[["0"], ["1"]],
                  barriers=[{"name": "obs", "h": "1 - x", "rate": "a"}])  # fmt: skip
    with pytest.raises(ConfigError, match=r"system\.barriers\.0\.rate: h has relative degree 2"):
        parse_config(data)


def test_acc_rows_match_the_hand_derived_rows():
    """ACC (Ames et al. 2014): h = z − τv, V = (v − v_d)², F_r = f₀ + f₁v + f₂v².
    CBF row: τ/M u ≤ v₀ − v + τF_r/M + α(z − τv); CLF row: 2(v − v_d)/M u − δ ≤
    2(v − v_d)F_r/M − kV; bounds u ≤ 0.3Mg, −u ≤ 0.3Mg; P = diag(2/M², 2·1), q = 0."""
    cfg = load_config(
        CONFIGS / "acc.yaml", ["controller.params.alpha=2.5", "controller.params.k=4"]
    )
    sc = build_scenario(cfg)
    M, f0, f1, f2, g, v0, vd, tau = 1650.0, 0.1, 5.0, 0.25, 9.81, 13.89, 24.0, 1.8
    x = np.array([[20.0, 100.0], [15.0, 40.0], [27.0, 70.0]])
    v, z = x.T
    Fr = f0 + f1 * v + f2 * v**2
    G, h = sc.controller.constraints(0.3, x, np.array([[2.5, 4.0]] * 3))
    assert sc.controller.row_names == ("cbf_headway", "clf_speed", "u_max", "u_min")
    np.testing.assert_allclose(G[:, 0], [[tau / M, 0.0]] * 3, rtol=1e-14)
    np.testing.assert_allclose(h[:, 0], v0 - v + tau * Fr / M + 2.5 * (z - tau * v), rtol=1e-13)
    np.testing.assert_allclose(G[:, 1, 0], 2 * (v - vd) / M, rtol=1e-14)
    np.testing.assert_allclose(G[:, 1, 1], -1.0)
    np.testing.assert_allclose(h[:, 1], 2 * (v - vd) * Fr / M - 4.0 * (v - vd) ** 2, rtol=1e-13)
    np.testing.assert_allclose(G[:, 2:], [[[1.0, 0.0], [-1.0, 0.0]]] * 3)
    np.testing.assert_allclose(h[:, 2:], 0.3 * M * g, rtol=1e-15)
    np.testing.assert_allclose(sc.controller.P(), np.diag([2 / M**2, 2.0]), rtol=1e-15)
    np.testing.assert_allclose(sc.controller.q(0.0, x), 0.0)
    # the dynamics: v̇ = −F_r/M + u/M, ż = v₀ − v
    np.testing.assert_allclose(sc.dynamics.f(0.0, x), np.stack([-Fr / M, v0 - v], -1), rtol=1e-14)
    np.testing.assert_allclose(sc.dynamics.g(0.0, x), [[[1 / M], [0.0]]] * 3, rtol=1e-15)


def test_double_integrator_hocbf_row_matches_the_hand_derived_row():
    """h = ‖p − c‖² − r², ḣ = 2(p − c)·v, ψ₁ = ḣ + p₁h; row ψ̇₁ + p₂ψ₁ ≥ 0 with
    ψ̇₁ = 2‖v‖² + 2(p − c)·a + p₁ḣ: G = −2(p − c), h_G = 2‖v‖² + p₁ḣ + p₂ψ₁."""
    sc = build_scenario(load_config(CONFIGS / "double_integrator.yaml"))
    rng = np.random.default_rng(4)
    x = rng.normal(size=(6, 4)) * 2
    theta = rng.uniform(0.5, 5.0, size=(6, 3))  # p1, p2, k
    G, h = sc.controller.constraints(0.0, x, theta)
    c = np.array([4.0, 0.3])
    d, vel = x[:, :2] - c, x[:, 2:]
    hv = (d**2).sum(1) - 1.0
    hdot = 2 * (d * vel).sum(1)
    psi1 = hdot + theta[:, 0] * hv
    np.testing.assert_allclose(G[:, 0, :2], -2 * d, rtol=1e-14)
    expected = 2 * (vel**2).sum(1) + theta[:, 0] * hdot + theta[:, 1] * psi1
    np.testing.assert_allclose(h[:, 0], expected, rtol=1e-12)
    (cert,) = sc.controller.barriers
    assert cert.relative_degree == 2 and cert.params == ("p1", "p2")


def test_cubic_class_k_enters_the_row_as_alpha_h_cubed():
    cubic = [{"name": "h", "h": "1 - x", "rate": "a", "class_k": "cubic"}]
    cfg = parse_config(system(barriers=cubic, controller={"params": {"a": 2.0}}))
    sc = build_scenario(cfg)
    x = np.array([[0.5], [-1.0]])
    G, h = sc.controller.constraints(0.0, x, np.array([[2.0], [2.0]]))
    np.testing.assert_allclose(G[:, 0, 0], 1.0)
    np.testing.assert_allclose(h[:, 0], 2.0 * (1 - x[:, 0]) ** 3, rtol=1e-15)


@pytest.mark.parametrize(
    ("cost", "words"),
    [
        ("u**3", ["degree 3"]),
        ("sin(u)", ["polynomial of degree at most 2"]),
        ("-u**2", ["not convex"]),
        ("x*u**2", ["must not depend on t or the state", "x"]),
        ("uu**2", ["unknown name `uu`", "`u`"]),
    ],
)
def test_costs_that_are_not_qp_costs_are_refused_naming_the_key(cost, words):
    with pytest.raises(ConfigError) as info:
        parse_config(system(cost=cost))
    (line,) = [p for p in info.value.problems if p.startswith("system.cost:")]
    assert all(w in line for w in words), line


def test_cost_with_state_dependent_linear_part_and_lp_cost():
    """cost = u² − 2 x u: P = 2, q = −2x (depends on x); cost = −u: an LP (P = 0, q = −1)."""
    sc = build_scenario(parse_config(system(cost="u**2 - 2*x*u")))
    x = np.array([[0.5], [2.0]])
    np.testing.assert_allclose(sc.controller.P(), [[2.0]])
    np.testing.assert_allclose(sc.controller.q(0.0, x)[:, 0], -2 * x[:, 0])
    lp = build_scenario(parse_config(system(cost="-u")))
    assert not lp.controller.P().any()
    np.testing.assert_allclose(lp.controller.q(0.0, x)[:, 0], -1.0)


def test_time_varying_expression_bounds_are_rows_evaluated_at_t():
    bounds = {"u": ["-1 - t", "2*x + 1"]}
    cfg = parse_config(system(controller={"params": {"a": 1.0}, "input_bounds": bounds}))
    sc = build_scenario(cfg)
    x = np.array([[0.5], [1.5]])
    G, h = sc.controller.constraints(np.array([0.0, 2.0]), x, np.array([[1.0], [1.0]]))
    assert sc.controller.row_names == ("cbf_h", "u_max", "u_min")
    np.testing.assert_allclose(h[:, 1], 2 * x[:, 0] + 1)  # u ≤ 2x + 1
    np.testing.assert_allclose(h[:, 2], [1.0, 3.0])  # −u ≤ 1 + t
    np.testing.assert_allclose(G[:, 1:, 0], [[1.0, -1.0]] * 2)


def test_infinite_bound_sides_give_no_row():
    bounds = {"u": [float("-inf"), 3.0]}
    cfg = parse_config(system(controller={"params": {"a": 1.0}, "input_bounds": bounds}))
    assert build_scenario(cfg).controller.row_names == ("cbf_h", "u_max")


def test_values_not_finite_at_x0_are_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"system\.f: is not finite.*at x0 = \[0.0\]"):
        parse_config(system(x0=[0.0], f=["1/x"]))
    with pytest.raises(ConfigError, match=r"system\.barriers\.0\.h: is not finite"):
        parse_config(system(x0=[-1.0], barriers=[{"name": "h", "h": "sqrt(x)", "rate": "a"}]))
    assert math.isfinite(
        build_scenario(parse_config(system(f=["1/x"]))).dynamics.f(0, np.array([[0.5]]))[0, 0]
    )

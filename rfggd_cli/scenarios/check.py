r"""One step of a scenario before any long work: its model's methods, one QP, one Euler step and
one sensitivity pass, each checked, so that a mistake in a scenario's code fails at once.

A scenario written in Python (a module named by ``scenario: mod:NAME``, a plugin) is code that
no config schema sees: a high-order barrier without ``value()``, a ``g`` of the wrong shape, a
model that does not take the complex numbers of the complex step. Such a mistake used to
surface after the whole adaptation, when the trajectory was written. :func:`check_scenario`
calls, at (t₀, x₀, θ₀) and for a batch of B = 2 copies of x₀ (the shapes of every later call;
two, so that a method that ignores the batch shows):

* the dynamics: f(t, x) → (B, n_x), g(t, x) → (B, n_x, n_u);
* each barrier and CLF: value(t (B,), x) → (B,) (h itself, as the trajectory records it) and
  value_and_grads(t, x, θ (B, n_θ)) → (ψ, ∂ψ/∂t, ∇ₓψ) of shapes (B,), (B,), (B, n_x);
* the reward r(t, x, u) → (B,) and the extra trajectory columns (each (B,)), if any;
* the QP rows (G (B, p, n_z), h_G (B, p)), then one rollout step (the QP and the Euler step)
  and the sensitivities of that step (:func:`~rfggd_cli.sensitivity.rollout_jacobians`);

every array finite. The first problem is a ConfigError naming the scenario and the method:

    scenario pendulum: value() of barrier 'h' returned None, expected an array of shape (2,)

(a certificate that raises is ``... value() of barrier 'h' failed: TypeError: ...``). The CLI's
``validate``, ``run``, ``sweep`` and ``compare`` run :func:`check_config` before anything else,
for every scenario that is not rfggd's own; it costs a horizon of one step (milliseconds, plus
loading the compiled QP kernel where the QP has more than one variable).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np

from rfggd_cli.closed_loop import rollout
from rfggd_cli.config.models import ExperimentConfig
from rfggd_cli.config.registry import is_builtin
from rfggd_cli.control.certificates import Certificate
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.errors import ConfigError, RfggdError
from rfggd_cli.scenarios.build import build_scenario
from rfggd_cli.sensitivity import rollout_jacobians

BATCH = 2  # copies of x₀ every method is called with


class _Check:
    """Calls one method after another; the first failure is a ConfigError naming it."""

    def __init__(self, name: str) -> None:
        self.name = name

    def fail(self, what: str, problem: str, cause: BaseException | None = None) -> NoReturn:
        raise ConfigError(f"scenario {self.name}: {what} {problem}") from cause

    def call(self, what: str, fn: Callable[[], Any], hint: str = "") -> Any:
        """``fn()``; any exception but rfggd's own is the scenario's failure."""
        try:
            return fn()
        except RfggdError:
            raise
        except Exception as exc:
            self.fail(what, f"failed: {type(exc).__name__}: {exc}{hint}", exc)

    def array(self, what: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
        """``value`` as a finite float array of exactly ``shape``."""
        expected = f"expected an array of shape {shape}"
        if len(shape) == 1:
            expected += f", one value per row of x ({shape[0]} states)"
        if value is None:
            self.fail(what, f"returned None, {expected}")
        try:
            out = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            self.fail(what, f"returned {type(value).__name__}, {expected}")
        if out.shape != shape:
            self.fail(what, f"returned an array of shape {out.shape}, {expected}")
        if not np.isfinite(out).all():
            self.fail(what, "returned a value that is not finite (NaN or inf) at x0, t = t0")
        return out


def _hint(cert: Certificate) -> str:
    """Why the inherited value() fails for a high-order barrier (its ψ needs θ)."""
    if type(cert).value is Certificate.value and len(cert.params) > 1:
        return (
            " (the inherited value() calls value_and_grads(t, x) without θ; a high-order "
            "barrier defines value(t, x), returning h itself)"
        )
    return ""


def _certificates(c: _Check, scenario: Scenario, t: float, x: np.ndarray, th: np.ndarray) -> None:
    ctrl, B, n_x = scenario.controller, x.shape[0], x.shape[1]
    kinds = [("barrier", b) for b in ctrl.barriers] + [("CLF", v) for v in ctrl.clfs]
    for kind, cert in kinds:
        where = f"of {kind} {cert.name!r}"
        h = c.call(f"value() {where}", lambda cert=cert: cert.value(np.full(B, t), x),
                   _hint(cert))  # fmt: skip
        c.array(f"value() {where}", h, (B,))
        what = f"value_and_grads() {where}"
        out = c.call(what, lambda cert=cert: cert.value_and_grads(t, x, th))
        if not isinstance(out, tuple | list) or len(out) != 3:
            c.fail(what, f"returned {type(out).__name__}, expected (ψ, ∂ψ/∂t, ∇ψ)")
        for part, value, shape in zip(("ψ", "∂ψ/∂t", "∇ψ"), out, [(B,), (B,), (B, n_x)],
                                      strict=True):  # fmt: skip
            c.array(f"{what} ({part})", value, shape)


def _model(c: _Check, scenario: Scenario, t: float, x: np.ndarray) -> None:
    dyn, B = scenario.dynamics, x.shape[0]
    c.array("f() of the dynamics", c.call("f() of the dynamics", lambda: dyn.f(t, x)),
            (B, dyn.n_x))  # fmt: skip
    c.array("g() of the dynamics", c.call("g() of the dynamics", lambda: dyn.g(t, x)),
            (B, dyn.n_x, dyn.n_u))  # fmt: skip
    u = np.zeros((B, dyn.n_u))
    if scenario.reward is not None:
        r = c.call("the reward r(t, x, u)", lambda: scenario.reward(t, x, u))
        c.array("the reward r(t, x, u)", r, (B,))
    if scenario.extras is not None:
        ts = np.full(B, t)
        extra = c.call("extras(t, x)", lambda: scenario.extras(ts, x))
        if not hasattr(extra, "items"):
            c.fail("extras(t, x)", f"returned {type(extra).__name__}, expected a mapping")
        for column, values in extra.items():
            c.array(f"extras(t, x) column {column!r}", values, (B,))


def check_scenario(scenario: Scenario, *, name: str | None = None, backend: str = "fast") -> None:
    """One step of ``scenario`` (module docstring); ConfigError naming ``name`` (default: the
    scenario's) and the method at the first problem."""
    c = _Check(name or scenario.name)
    ctrl, dyn = scenario.controller, scenario.dynamics
    t = float(scenario.t0)
    x = np.broadcast_to(np.asarray(scenario.x0, dtype=float), (BATCH, dyn.n_x)).copy()
    theta = np.asarray(scenario.theta0, dtype=float)
    th = np.broadcast_to(theta, (BATCH, theta.size)).copy()
    _model(c, scenario, t, x)
    _certificates(c, scenario, t, x, th)
    G, h = c.call("the QP rows", lambda: ctrl.constraints(t, x, th))
    c.array("the QP rows (G)", G, (BATCH, ctrl.n_rows, ctrl.n_z))
    c.array("the QP rows (h)", h, (BATCH, ctrl.n_rows))
    roll = c.call("one closed-loop step (QP and Euler step)",
                  lambda: rollout(scenario, theta, 1, backend=backend))  # fmt: skip
    c.call("the sensitivities of one step (complex-step derivatives of the model)",
           lambda: rollout_jacobians(scenario, roll, 0))  # fmt: skip


def check_config(config: ExperimentConfig) -> Scenario | None:
    """The config's scenario, built and checked for one step (:func:`check_scenario`), unless
    it is one of rfggd's own (then None: nothing is built).

    rfggd's own scenarios (the built-in modules; an expression system's generated rows are
    checked when its block is validated) are rfggd's code, tested with it: they are not built
    here, so that validating one stays free of the compiled kernels. An exception of
    ``build(config)`` itself propagates as it is (the CLI reports it with its type, exit code
    1), as before; what the built scenario's methods do is checked.
    """
    if is_builtin(config.spec):
        return None
    scenario = build_scenario(config)
    check_scenario(scenario, name=config.spec.name, backend=config.controller.backend)
    return scenario


__all__ = ["BATCH", "check_config", "check_scenario"]

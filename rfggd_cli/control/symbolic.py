r"""Control-affine systems written as expressions: derivatives by sympy, compiled to NumPy.

A system ẋ = f(t, x) + g(t, x) u with states x, inputs u, constants c and the time t, and its
certificates, turned into the same pieces as a hand-written scenario
(:mod:`rfggd_cli.control.expression_parts`: dynamics, certificates, reward, bounds; and the
cost), so that the CBF-CLF-QP assembly, the rollout and the sensitivities are the same code for
both.

Derivatives (sympy, exact; :mod:`rfggd_cli.control.lie`):

* **relative degree** r of a barrier h: with ψ₀ = h and ψᵢ = Dψᵢ₋₁ + pᵢ κ(ψᵢ₋₁) (the high-order
  CBF of Xiao & Belta; κ(ψ) = ψ or ψ³), r is the smallest i ≥ 1 with L_gψᵢ₋₁ ≢ 0. The QP row is
  that of ψ_{r−1} with rate p_r: ∂ψ_{r−1}/∂t + ∇ψ_{r−1}·(f + g u) ≥ −p_r κ(ψ_{r−1}), so ψ_{r−1}
  and its gradient ∂/∂t, ∇ₓ are compiled as functions of (t, x, θ) (they contain p₁ … p_{r−1});
* a Lyapunov function V gives its row from V, ∂V/∂t, ∇V (relative degree one is assumed);
* the **cost** c(t, x, u), at most quadratic in u: H = ∂²c/∂u² (must be constant in t and x and
  positive semidefinite) and l(t, x) = ∂c/∂u at u = 0, so that c = ½uᵀHu + lᵀu + const.

**Run-time signals** s (``signals``: a nominal input, a reference) are inputs to the controller
that are neither states nor constants. They are extra entries at the end of the state vector,
x = (x_p, s), with f = 0 and g = 0 there, so every Lie derivative treats them as constant
(ṡ = 0 in Dφ). A signal given as a function of t only (``signal_values``, e.g. a reference
x_ref(t)) is substituted wherever it is named instead, so its time derivative enters the rows;
its entry stays in x (set by the dynamics, unread by the rows). Signals with expressions make
the dynamics a :class:`~rfggd_cli.control.expression_parts.SignalDynamics`, which sets them at
every step.

Compiled functions are complex-safe (:mod:`rfggd_cli.control.compiled`): the sensitivities
differentiate them by complex step.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy

from rfggd_cli.control.cbf_clf_qp import BoundRow, NormBoundRow, RobustRow
from rfggd_cli.control.compiled import Compiled, compile_exprs
from rfggd_cli.control.cost_bounds import bounds as bound_rows
from rfggd_cli.control.cost_bounds import conic_rows
from rfggd_cli.control.cost_bounds import cost as cost_terms
from rfggd_cli.control.expression_parts import (
    ExpressionCertificate,
    ExpressionDynamics,
    ExpressionReward,
    SignalDynamics,
)
from rfggd_cli.control.lie import Budget, Symbols, ZeroTest, drift, input_gain, make_symbols
from rfggd_cli.control.system_source import (
    BarrierSource,
    CLFSource,
    Collector,
    Row,
    SystemErrors,
    SystemSource,
)

Check = Callable[[float, np.ndarray, np.ndarray], list[np.ndarray]]  # (t, x, θ) -> values


@dataclass
class CompiledSystem:
    """Everything a scenario needs, compiled; ``rows`` are the derived QP rows as expressions."""

    dynamics: ExpressionDynamics
    barriers: tuple[ExpressionCertificate, ...]
    clfs: tuple[ExpressionCertificate, ...]
    cost_hessian: tuple[tuple[float, ...], ...] | None
    linear_cost: Callable[[Any, Any], Any] | tuple[float, ...]
    bounds: tuple[BoundRow, ...]
    reward: ExpressionReward | None
    param_names: tuple[str, ...]
    rows: list[Row]
    checks: list[tuple[str, Callable[[float, np.ndarray, np.ndarray], list[np.ndarray]]]]
    seconds: float = 0.0  # the symbolic work: deriving and compiling (``rfggd validate`` says)
    signals: tuple[str, ...] = ()  # the run-time signals, the last entries of the state vector
    signal_values: dict[str, sympy.Expr] | None = None  # s(t, x_p) of those given one
    of_time: tuple[str, ...] = ()  # the signals given as functions of t: substituted in the rows
    norm_bounds: tuple[NormBoundRow, ...] = ()  # cones ‖u_I‖₂ ≤ c_I(t, x)
    robust: tuple[RobustRow, ...] = ()  # rows whose margin covers σ(t, x)‖(1, u)‖₂


@dataclass
class _Derivation:
    """What deriving one system needs at every step: its symbols and constants, the parsed f and
    g, the zero test, the parameters in θ order, and the problems found so far."""

    src: SystemSource
    sym: Symbols
    consts: tuple[float, ...]
    col: Collector
    f: list[sympy.Expr]
    g: sympy.Matrix
    zero: ZeroTest
    thetas: list[sympy.Dummy]
    budget: Budget
    signal_values: dict[str, sympy.Expr]

    @property
    def names(self) -> dict[str, sympy.Symbol]:
        """The names an expression in t and x may use (no inputs)."""
        return self.sym.table(inputs=False)

    def compiled(self, exprs: Sequence[sympy.Expr], with_theta: bool = False) -> Compiled:
        thetas = self.thetas if with_theta else []
        return compile_exprs(exprs, self.sym.t, self.sym.states, thetas, self.sym.constants)


def _derivation(src: SystemSource) -> _Derivation:
    """Parse f and g (SystemErrors if they do not parse) and set up the derivation."""
    sym = make_symbols(src.states, src.inputs, [n for n, _ in src.constants], src.signals)
    consts = tuple(float(v) for _, v in src.constants)
    col = Collector()
    values = _signal_values(src, sym, col)
    sym.replaced.update({n: e for n, e in values.items() if not e.free_symbols & set(sym.plant)})
    xnames = sym.table(inputs=False)
    zero_rows = len(src.signals)  # f = 0 and g = 0 in the signal rows
    f = [col.parse(f"{src.key}.f.{i}", e, xnames) for i, e in enumerate(src.f)]
    f += [sympy.Integer(0)] * zero_rows
    g_entries = [
        [col.parse(f"{src.key}.g.{i}.{j}", e, xnames) for j, e in enumerate(row)]
        for i, row in enumerate(src.g)
    ]
    g_entries += [[sympy.Integer(0)] * len(src.inputs)] * zero_rows
    if col.problems:
        raise SystemErrors(col.problems)
    thetas = [sym.param(n) for n in src.param_order]
    zero = ZeroTest(sym, consts)
    if all(zero(e) for row in g_entries for e in row):
        raise SystemErrors(
            [f"{src.key}.g: every entry is zero, so no input acts on the system (no barrier or "
             "CLF could constrain u)"]
        )  # fmt: skip
    return _Derivation(
        src, sym, consts, col, f, sympy.Matrix(g_entries), zero, thetas, Budget(), values
    )


def _signal_values(src: SystemSource, sym: Symbols, col: Collector) -> dict[str, sympy.Expr]:
    """The expressions s(t, x_p) of the signals given one, parsed in t, the plant states and
    the constants (not the signals, inputs or rates: each is a problem naming its key)."""
    names = {"t": sym.t, **{s.name: s for s in sym.plant}, **{c.name: c for c in sym.constants}}
    values = {}
    for name, text in src.signal_values:
        expr = col.parse(f"{src.signals_key}.{name}", text, names)
        if expr is not None:
            values[name] = expr
    return values


def _state_function(d: _Derivation, key: str, text: str | float) -> sympy.Expr | None:
    """A barrier's h or a CLF's V: parsed, and depending on the state (else a problem)."""
    expr = d.col.parse(key, text, d.names)
    if expr is not None and not expr.free_symbols & set(d.sym.plant):
        d.col.problems.append(f"{key}: does not depend on the state ({', '.join(d.src.states)})")
        return None
    return expr


class _OverBudget(Exception):
    """A derived expression beyond the derivation budget (the message says which)."""


def _relative_degree(d: _Derivation, b: BarrierSource, h: sympy.Expr) -> tuple[int, sympy.Expr]:
    """(r, ψ_{r−1}) of a barrier (module docstring); r = 0 when no input appears in its first
    n + 1 time derivatives. Derivatives beyond the given rates are taken only to report r.
    Raises _OverBudget when a derivative grows beyond the budget."""
    psi = h
    for order in range(1, len(d.src.states) + 2):
        if not all(d.zero(e) for e in input_gain(psi, d.sym, d.g)):
            return order, psi
        if order <= len(b.rates) - 1:
            psi = drift(psi, d.sym, d.f) + d.sym.param(b.rates[order - 1]) * _kappa(psi, b.class_k)
        else:
            psi = drift(psi, d.sym, d.f)  # keep differentiating to report the degree
        why = d.budget.check(psi, f"its time derivative of order {order}")
        if why is not None:
            raise _OverBudget(why)
    return 0, psi


def _barrier(
    d: _Derivation, b: BarrierSource, exprs: dict[str, sympy.Expr]
) -> tuple[ExpressionCertificate, Row] | None:
    """A barrier's certificate and derived row (None, with a problem, when it has none); its h
    goes into ``exprs`` once it parses and depends on the state (the reward may name it)."""
    h = _state_function(d, f"{b.key}.h", b.h)
    if h is None:
        return None
    exprs[b.name] = h
    try:
        r, psi = _relative_degree(d, b, h)
    except _OverBudget as exc:
        d.col.problems.append(f"{b.key}.h: {exc}")
        return None
    if r == 0:
        d.col.problems.append(
            f"{b.key}.h: no input appears in its first {len(d.src.states) + 1} time "
            "derivatives (relative degree undefined)"
        )
        return None
    if len(b.rates) != r:
        example = ", ".join(f"p{i}_{b.name}" for i in range(1, r + 1))
        d.col.problems.append(
            f"{b.key}.rate: h has relative degree {r}, so give {r} rate name(s), e.g. "
            f"[{example}], got {list(b.rates)}"
        )
        return None
    sym = d.sym
    grads = [sympy.diff(psi, x) for x in sym.states]
    over = d.budget.spend([psi, sympy.diff(psi, sym.t), *grads], "its row")
    if over is not None:
        d.col.problems.append(f"{b.key}.h: {over}")
        return None
    cert = ExpressionCertificate(
        name=b.name,
        param=b.rates[-1],
        lower_params=tuple(b.rates[:-1]),
        class_k=b.class_k,
        relative_degree=r,
        value_fn=d.compiled([h]),
        row_fn=d.compiled([psi, sympy.diff(psi, sym.t), *grads], with_theta=True),
        consts=d.consts,
    )
    p_r = sym.param(b.rates[-1])
    note = f"relative degree {r}, rate{'s' if r > 1 else ''} {', '.join(b.rates)}"
    row = Row(f"cbf_{b.name}", note, [-e for e in input_gain(psi, sym, d.g)],
              drift(psi, sym, d.f) + p_r * _kappa(psi, b.class_k))  # fmt: skip
    return cert, row


def _clf(
    d: _Derivation, c: CLFSource, exprs: dict[str, sympy.Expr]
) -> tuple[ExpressionCertificate, Row] | None:
    """A CLF's certificate and derived row (None, with a problem, when it has none); its V goes
    into ``exprs`` once it parses and depends on the state."""
    V = _state_function(d, f"{c.key}.V", c.V)
    if V is None:
        return None
    exprs[c.name] = V
    sym = d.sym
    grads = [sympy.diff(V, x) for x in sym.states]
    over = d.budget.spend([V, sympy.diff(V, sym.t), *grads], "its row")
    if over is not None:
        d.col.problems.append(f"{c.key}.V: {over}")
        return None
    cert = ExpressionCertificate(
        name=c.name,
        param=c.rate,
        lower_params=(),
        class_k="linear",
        relative_degree=1,
        value_fn=d.compiled([V]),
        row_fn=d.compiled([V, sympy.diff(V, sym.t), *grads], with_theta=True),
        consts=d.consts,
    )
    row = Row(f"clf_{c.name}", f"rate {c.rate}, slack weight {c.slack_weight:g}",
              input_gain(V, sym, d.g), -drift(V, sym, d.f) - sym.param(c.rate) * V)  # fmt: skip
    return cert, row


def _reward(d: _Derivation, certificates: Mapping[str, sympy.Expr]) -> ExpressionReward | None:
    """The reward r(t, x, u), which may name the barriers and CLFs (None without one)."""
    src, sym = d.src, d.sym
    if src.reward is None:
        return None
    names = {**sym.table(inputs=True), **certificates}
    expr = d.col.parse(f"{src.key}.reward", src.reward, names)
    if expr is None:
        return None
    fn = compile_exprs([expr], sym.t, [*sym.states, *sym.inputs], [], sym.constants)
    return ExpressionReward(fn, d.consts)


def _checks(
    src: SystemSource, dynamics: ExpressionDynamics, rows: list[tuple[str, Check]],
    linear: Any, reward: ExpressionReward | None, bounds: tuple[BoundRow, ...],
) -> list[tuple[str, Check]]:  # fmt: skip
    """Every part of the system evaluated at a point, by key (``nonfinite_at``)."""
    checks: list[tuple[str, Check]] = [
        (f"{src.key}.f", lambda t, x, th: list(dynamics.f(t, x).T)),
        (f"{src.key}.g", lambda t, x, th: list(dynamics.g(t, x).reshape(1, -1).T)),
        *rows,
    ]
    if isinstance(dynamics, SignalDynamics) and dynamics.signal_fn is not None:
        fn, names = dynamics.signal_fn, [n for n, _ in src.signal_values]
        checks += [(f"{src.signals_key}.{name}",
                    lambda t, x, th, j=j: [fn(t, x, None, dynamics.consts)[j]])
                   for j, name in enumerate(names)]  # fmt: skip
    if callable(linear):
        checks.append((f"{src.key}.cost", lambda t, x, th: list(linear(t, x).T)))
    if reward is not None:
        n_u = len(src.inputs)
        checks.append(
            (f"{src.key}.reward", lambda t, x, th: [reward(t, x, np.zeros((x.shape[0], n_u)))])
        )
    for b in bounds:
        if callable(b.value):
            checks.append((f"{src.bounds_key}.{b.name}", lambda t, x, th, b=b: [b.rhs(t, x)]))
    return checks


def compile_system(src: SystemSource) -> CompiledSystem:
    """Derive and compile a system (module docstring); raises SystemErrors with every problem."""
    start = time.perf_counter()
    d = _derivation(src)
    barriers, clfs, rows, row_checks = [], [], [], []
    exprs: dict[str, sympy.Expr] = {}  # the barriers' h and the CLFs' V, by name
    parts = [*((_barrier, b, barriers, "h") for b in src.barriers),
             *((_clf, c, clfs, "V") for c in src.clfs)]  # fmt: skip
    for derive, source, certificates, function in parts:
        if d.budget.exhausted:  # said once, at the part that passed it
            break
        try:
            found = derive(d, source, exprs)
        except RecursionError:  # the parser's depth limit leaves room; a derivative may not
            d.col.problems.append(f"{source.key}.{function}: is nested too deeply to differentiate")
            continue
        if found is None:
            continue
        cert, row = found
        certificates.append(cert)
        rows.append(row)
        row_checks.append((f"{source.key}.{function}", _row_check(cert)))
    const_values = dict(zip(d.sym.constants, d.consts, strict=True))
    hessian, linear = cost_terms(src, d.sym, d.col, const_values, d.compiled, d.zero)
    bounds = bound_rows(src, d.sym, d.col, d.compiled, d.consts)
    norm_bounds, robust = conic_rows(src, d.sym, d.col, d.compiled, d.consts)
    reward = _reward(d, exprs)
    if d.col.problems:
        raise SystemErrors(d.col.problems)
    dynamics = _dynamics(d)
    checks = _checks(src, dynamics, row_checks, linear, reward, bounds)
    checks += _conic_checks(src, norm_bounds, robust)
    return CompiledSystem(dynamics, tuple(barriers), tuple(clfs), hessian, linear, bounds,
                          reward, tuple(src.param_order), rows, checks,
                          time.perf_counter() - start, tuple(src.signals), d.signal_values,
                          tuple(d.sym.replaced), norm_bounds, robust)  # fmt: skip


def _conic_checks(
    src: SystemSource, norm_bounds: tuple[NormBoundRow, ...], robust: tuple[RobustRow, ...]
) -> list[tuple[str, Check]]:
    """The conic rows' expressions evaluated at a point, by key (``nonfinite_at``)."""
    checks: list[tuple[str, Check]] = [
        (f"{src.norm_bounds_key}.{i}.max", lambda t, x, th, nb=nb: [nb.rhs(t, x)])
        for i, nb in enumerate(norm_bounds) if callable(nb.value)
    ]  # fmt: skip
    keys = [c.key for c in (*src.barriers, *src.clfs)]
    checks += [(f"{keys[r.row]}.robust.sigma", lambda t, x, th, r=r: [r.value(t, x)])
               for r in robust if callable(r.sigma)]  # fmt: skip
    return checks


def _dynamics(d: _Derivation) -> ExpressionDynamics:
    """ẋ = f + g u over the whole state (plant, then signals); a SignalDynamics when some
    signals have expressions (module docstring)."""
    src, g = d.src, d.g
    parts = (
        (*src.states, *src.signals),
        tuple(src.inputs),
        d.compiled(d.f),
        d.compiled([g[i, j] for i in range(g.shape[0]) for j in range(g.shape[1])]),
        d.consts,
    )
    if not d.signal_values:
        return ExpressionDynamics(*parts)
    index = tuple(len(src.states) + src.signals.index(n) for n in d.signal_values)
    return SignalDynamics(*parts, d.compiled(list(d.signal_values.values())), index)


def _kappa(psi: sympy.Expr, class_k: str) -> sympy.Expr:
    return psi if class_k == "linear" else psi**3


def _row_check(cert: ExpressionCertificate) -> Callable:
    def check(t: float, x: np.ndarray, theta: np.ndarray) -> list[np.ndarray]:
        value, dt, grad = cert.value_and_grads(t, x, theta)
        return [cert.value(t, x), value, dt, *grad.T]

    return check


def nonfinite_at(system: CompiledSystem, t0: float, x0: np.ndarray, theta: np.ndarray) -> list[str]:
    """Keys of the system parts that are NaN or ±inf at (t₀, x₀) with parameters θ (a value
    too large for a float, which Python arithmetic on the constants raises for, included)."""
    x = np.asarray(x0, dtype=float)[None]
    th = np.asarray(theta, dtype=float)[None]
    bad = []
    with np.errstate(all="ignore"):
        for key, check in system.checks:
            try:
                values = np.concatenate(
                    [np.ravel(np.asarray(v, dtype=float)) for v in check(t0, x, th)]
                )
            except ArithmeticError:  # e.g. M**1000 or 10**1000 with the constants as floats
                bad.append(key)
                continue
            if not np.isfinite(values).all():
                bad.append(key)
    return bad


__all__ = [
    "BarrierSource",
    "CLFSource",
    "CompiledSystem",
    "SystemErrors",
    "SystemSource",
    "compile_system",
    "nonfinite_at",
]

r"""Control-affine systems written as expressions: derivatives by sympy, compiled to NumPy.

A system ẋ = f(t, x) + g(t, x) u with states x, inputs u, constants c and the time t, and its
certificates, turned into the same pieces as a hand-written scenario (dynamics, certificates,
cost, bound rows, reward), so that the CBF-CLF-QP assembly, the rollout and the sensitivities are
the same code for both.

Derivatives (sympy, exact):

* drift and input Lie derivatives of a function φ(t, x):  Dφ = ∂φ/∂t + ∇φ·f,  L_gφ = ∇φ·g;
* **relative degree** r of a barrier h: with ψ₀ = h and ψᵢ = Dψᵢ₋₁ + pᵢ κ(ψᵢ₋₁) (the high-order
  CBF of Xiao & Belta; κ(ψ) = ψ or ψ³), r is the smallest i ≥ 1 with L_gψᵢ₋₁ ≢ 0. The QP row is
  that of ψ_{r−1} with rate p_r: ∂ψ_{r−1}/∂t + ∇ψ_{r−1}·(f + g u) ≥ −p_r κ(ψ_{r−1}), so ψ_{r−1}
  and its gradient ∂/∂t, ∇ₓ are compiled as functions of (t, x, θ) (they contain p₁ … p_{r−1});
* a Lyapunov function V gives its row from V, ∂V/∂t, ∇V (relative degree one is assumed);
* the **cost** c(t, x, u), at most quadratic in u: H = ∂²c/∂u² (must be constant in t and x and
  positive semidefinite) and l(t, x) = ∂c/∂u at u = 0, so that c = ½uᵀHu + lᵀu + const.

"Identically zero" (relative degree) is decided by evaluating at random points first (a
nonzero value settles it), then by ``sympy.simplify``; an expression that stays numerically zero
at every sample point counts as zero.

Compiled functions (``sympy.lambdify`` with common-subexpression elimination) take NumPy arrays,
real or **complex**: the sensitivities differentiate them by complex step
(:mod:`rfggd_cli.complex_step`), which needs every function to be complex-analytic. abs, sign and
atan2 are not, so they are compiled in complex-safe forms that are exact for a real value plus an
infinitesimal imaginary part: |z| → z·sign(Re z), sign z → sign(Re z), atan2(y, x) →
atan2(Re y, Re x) + i (Re x Im y − Re y Im x)/((Re x)² + (Re y)²); derivatives of sign (sympy's
DiracDelta) are 0.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy

from rfggd_cli.control.cbf_clf_qp import BoundRow
from rfggd_cli.control.certificates import Certificate
from rfggd_cli.control.dynamics import ControlAffine
from rfggd_cli.control.xp import as_time
from rfggd_cli.expressions import ExpressionError, parse_expression

ZERO_TOL = 1e-12  # |value| / (1 + scale) below this at a sample point is "zero there"
SAMPLE_POINTS = 5  # random points of the numerical zero test
SAMPLE_SEED = 20220523  # fixed: the same system always gives the same decision
PSD_TOL = 1e-10  # relative: eigenvalues of H above −PSD_TOL·max|eig| are taken as ≥ 0


# --------------------------------------------------------------------------------------------
# Complex-safe functions and compilation
# --------------------------------------------------------------------------------------------


def _abs(z: Any) -> Any:
    return z * np.sign(np.real(z)) if np.iscomplexobj(z) else np.abs(z)


def _sign(z: Any) -> Any:
    return np.sign(np.real(z))


def _atan2(y: Any, x: Any) -> Any:
    if not (np.iscomplexobj(y) or np.iscomplexobj(x)):
        return np.arctan2(y, x)
    yr, yi, xr, xi = np.real(y), np.imag(y), np.real(x), np.imag(x)
    return np.arctan2(yr, xr) + 1j * (xr * yi - yr * xi) / (xr * xr + yr * yr)


def _zero(z: Any, *_: Any) -> Any:
    return 0.0 * np.real(z)


def _heaviside(z: Any, *_: Any) -> Any:
    return np.heaviside(np.real(z), 0.5)


_SAFE = {
    sympy.Abs: ("csafe_abs", _abs),
    sympy.sign: ("csafe_sign", _sign),
    sympy.atan2: ("csafe_atan2", _atan2),
    sympy.DiracDelta: ("csafe_zero", _zero),
    sympy.Heaviside: ("csafe_heaviside", _heaviside),
}
_SAFE_NAMESPACE = {name: fn for name, fn in _SAFE.values()}


def complex_safe(expr: sympy.Expr) -> sympy.Expr:
    """``expr`` with abs, sign, atan2 (and sign's derivatives) replaced by the complex-safe
    functions of the module docstring."""
    for func, (name, _) in _SAFE.items():
        expr = expr.replace(func, sympy.Function(name))
    return expr


@dataclass(frozen=True, eq=False)
class Compiled:
    """Expressions e_k(t, x, θ, c) compiled to one NumPy function.

    ``__call__(t, x, theta, consts)`` takes x (B, n_x), θ (B, n_θ) or None, t a float or (B,),
    consts a sequence of floats (or (B,) arrays) and returns a list of (B,) arrays.
    """

    fn: Callable[..., Any]
    n_x: int
    n_theta: int

    def __call__(self, t: Any, x: Any, theta: Any = None, consts: Sequence[Any] = ()) -> list:
        cols = [x[..., i] for i in range(self.n_x)]
        if self.n_theta:
            cols += [theta[..., j] for j in range(self.n_theta)]
        zero = 0.0 * x[..., 0]
        return [out + zero for out in self.fn(t, *cols, *consts)]


def compile_exprs(
    exprs: Sequence[sympy.Expr],
    t: sympy.Symbol,
    xs: Sequence[sympy.Symbol],
    thetas: Sequence[sympy.Symbol],
    consts: Sequence[sympy.Symbol],
) -> Compiled:
    """Compile expressions in (t, x, θ, c) (see :class:`Compiled`)."""
    safe = [complex_safe(sympy.sympify(e)) for e in exprs]
    fn = sympy.lambdify(
        (t, *xs, *thetas, *consts), safe, modules=[_SAFE_NAMESPACE, "numpy"], cse=True
    )
    return Compiled(fn, len(xs), len(thetas))


# --------------------------------------------------------------------------------------------
# Symbols and derivatives
# --------------------------------------------------------------------------------------------


@dataclass
class Symbols:
    """The symbols of a system: t, states, inputs, constants, parameters (θ, as dummies)."""

    t: sympy.Symbol
    states: list[sympy.Symbol]
    inputs: list[sympy.Symbol]
    constants: list[sympy.Symbol]
    params: dict[str, sympy.Dummy] = field(default_factory=dict)

    def param(self, name: str) -> sympy.Dummy:
        if name not in self.params:
            self.params[name] = sympy.Dummy(name, real=True)
        return self.params[name]

    def table(self, *, inputs: bool) -> dict[str, sympy.Symbol]:
        """Names an expression may use: t, states, constants (and inputs if ``inputs``)."""
        names = {"t": self.t}
        names.update({s.name: s for s in self.states})
        names.update({c.name: c for c in self.constants})
        if inputs:
            names.update({u.name: u for u in self.inputs})
        return names


def make_symbols(states: Sequence[str], inputs: Sequence[str], constants: Sequence[str]) -> Symbols:
    real = {"real": True}
    return Symbols(
        sympy.Symbol("t", **real),
        [sympy.Symbol(n, **real) for n in states],
        [sympy.Symbol(n, **real) for n in inputs],
        [sympy.Symbol(n, **real) for n in constants],
    )


def drift(expr: sympy.Expr, sym: Symbols, f: Sequence[sympy.Expr]) -> sympy.Expr:
    """Dφ = ∂φ/∂t + ∇φ·f."""
    return sympy.diff(expr, sym.t) + sum(
        (sympy.diff(expr, x) * fi for x, fi in zip(sym.states, f, strict=True)), sympy.Integer(0)
    )


def input_gain(expr: sympy.Expr, sym: Symbols, g: sympy.Matrix) -> list[sympy.Expr]:
    """L_gφ = ∇φ·g, one entry per input."""
    grad = [sympy.diff(expr, x) for x in sym.states]
    return [
        sum((grad[i] * g[i, j] for i in range(len(grad))), sympy.Integer(0))
        for j in range(g.shape[1])
    ]


class _ZeroTest:
    """Decides whether expressions vanish identically (module docstring)."""

    def __init__(self, sym: Symbols, constants: Sequence[float]) -> None:
        rng = np.random.default_rng(SAMPLE_SEED)
        self.points = {s: rng.normal(size=SAMPLE_POINTS) for s in (sym.t, *sym.states)}
        self.points.update(
            {c: np.full(SAMPLE_POINTS, v) for c, v in zip(sym.constants, constants, strict=True)}
        )
        self.sym = sym

    def __call__(self, expr: sympy.Expr) -> bool:
        expr = sympy.sympify(expr)
        if expr.is_zero:
            return True
        free = sorted(expr.free_symbols, key=str)
        pts = dict(self.points)
        rng = np.random.default_rng(SAMPLE_SEED + 1)
        for s in free:
            pts.setdefault(s, rng.uniform(0.5, 2.0, SAMPLE_POINTS))  # parameters
        with np.errstate(all="ignore"):
            fn = sympy.lambdify(free, complex_safe(expr), modules=[_SAFE_NAMESPACE, "numpy"])
            values = np.asarray(fn(*(pts[s] for s in free)), dtype=complex) + np.zeros(
                SAMPLE_POINTS
            )
        finite = np.isfinite(values)
        if np.any(np.abs(values[finite]) > ZERO_TOL):
            return False
        return bool(sympy.simplify(expr) == 0) or bool(finite.all())


# --------------------------------------------------------------------------------------------
# The pieces of a scenario
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ExpressionDynamics(ControlAffine):
    """ẋ = f(t, x) + g(t, x) u from compiled expressions, with constants ``consts``."""

    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    f_fn: Compiled
    g_fn: Compiled
    consts: tuple[float, ...]

    @property
    def n_x(self) -> int:  # type: ignore[override]
        return len(self.state_names)

    @property
    def n_u(self) -> int:  # type: ignore[override]
        return len(self.input_names)

    def f(self, t: Any, x: Any) -> Any:
        return np.stack(self.f_fn(t, x, None, self.consts), -1)

    def g(self, t: Any, x: Any) -> Any:
        flat = np.stack(self.g_fn(t, x, None, self.consts), -1)
        return flat.reshape(*flat.shape[:-1], self.n_x, self.n_u)


@dataclass(frozen=True, eq=False)
class ExpressionCertificate(Certificate):
    """A barrier or Lyapunov function from expressions: ``value`` is h(t, x) (or V), the row
    uses ψ (ψ_{r−1} of a high-order barrier) compiled as [ψ, ∂ψ/∂t, ∇ₓψ] in (t, x, θ)."""

    name: str
    param: str
    lower_params: tuple[str, ...]  # p₁ … p_{r−1} of a high-order barrier
    relative_degree: int
    value_fn: Compiled
    row_fn: Compiled
    consts: tuple[float, ...]
    class_k: str = "linear"

    @property
    def params(self) -> tuple[str, ...]:
        return (*self.lower_params, self.param)

    def value(self, t: Any, x: Any) -> Any:
        return self.value_fn(t, x, None, self.consts)[0]

    def value_and_grads(self, t: Any, x: Any, theta: Any = None) -> tuple[Any, Any, Any]:
        out = self.row_fn(t, x, theta, self.consts)
        return out[0], out[1], np.stack(out[2:], -1)


@dataclass(frozen=True, eq=False)
class ExpressionReward:
    """r(t, x, u) from a compiled expression; x (B, n_x), u (B, n_u) -> (B,)."""

    fn: Compiled
    consts: tuple[float, ...]

    def __call__(self, t: Any, x: Any, u: Any) -> Any:
        return self.fn(t, np.concatenate([x, u], axis=-1), None, self.consts)[0]


@dataclass(frozen=True, eq=False)
class ExpressionBound:
    """A bound u_lo(t, x) or u_hi(t, x) from a compiled expression."""

    fn: Compiled
    consts: tuple[float, ...]

    def __call__(self, t: Any, x: Any) -> Any:
        return self.fn(t, x, None, self.consts)[0] + 0.0 * as_time(t, x)


# --------------------------------------------------------------------------------------------
# A whole system
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BarrierSource:
    """A barrier as written: ``h`` (text or number), rate name(s), class-K family, config key."""

    name: str
    h: str | float
    rates: tuple[str, ...]
    class_k: str
    key: str  # where it is in the config, for messages (e.g. system.barriers.0)


@dataclass(frozen=True)
class CLFSource:
    """A Lyapunov function as written."""

    name: str
    V: str | float
    rate: str
    slack_weight: float
    key: str


@dataclass(frozen=True)
class SystemSource:
    """A system as written in a config; ``key`` prefixes every message (e.g. ``system``)."""

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    constants: tuple[tuple[str, float], ...]
    f: tuple[str | float, ...]
    g: tuple[tuple[str | float, ...], ...]
    barriers: tuple[BarrierSource, ...]
    clfs: tuple[CLFSource, ...]
    cost: str | float | None
    reward: str | float | None
    bounds: tuple[tuple[str, str | float, str | float], ...]  # (input, lo, hi)
    key: str = "system"
    bounds_key: str = "controller.input_bounds"
    param_order: tuple[str, ...] = ()


@dataclass
class Row:
    """One derived QP row, for ``rfggd validate``: G (per input) and h as sympy expressions."""

    name: str
    note: str
    G: list[sympy.Expr]
    h: sympy.Expr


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


class SystemErrors(Exception):
    """Problems found while deriving a system: one ``key.path: message`` line each."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = problems


class _Collector:
    def __init__(self) -> None:
        self.problems: list[str] = []

    def parse(self, key: str, value: Any, names: Mapping[str, sympy.Expr]) -> sympy.Expr | None:
        try:
            return parse_expression(value, names)
        except ExpressionError as exc:
            self.problems.append(f"{key}: {exc}")
            return None


def _depends_on_state(expr: sympy.Expr, sym: Symbols) -> bool:
    return bool(expr.free_symbols & set(sym.states))


def compile_system(src: SystemSource) -> CompiledSystem:
    """Derive and compile a system (module docstring); raises SystemErrors with every problem."""
    sym = make_symbols(src.states, src.inputs, [n for n, _ in src.constants])
    consts = tuple(float(v) for _, v in src.constants)
    const_values = dict(zip(sym.constants, consts, strict=True))
    col = _Collector()
    xnames = sym.table(inputs=False)
    f = [col.parse(f"{src.key}.f.{i}", e, xnames) for i, e in enumerate(src.f)]
    g_entries = [
        [col.parse(f"{src.key}.g.{i}.{j}", e, xnames) for j, e in enumerate(row)]
        for i, row in enumerate(src.g)
    ]
    if col.problems:
        raise SystemErrors(col.problems)
    g = sympy.Matrix(g_entries)
    zero = _ZeroTest(sym, consts)
    args = (sym.t, sym.states)
    order = list(src.param_order)
    thetas = [sym.param(n) for n in order]
    rows: list[Row] = []
    checks: list[tuple[str, Callable]] = []

    def compiled(exprs: Sequence[sympy.Expr], with_theta: bool = False) -> Compiled:
        return compile_exprs(exprs, args[0], args[1], thetas if with_theta else [], sym.constants)

    barriers, barrier_exprs = [], {}
    for b in src.barriers:
        h = col.parse(f"{b.key}.h", b.h, xnames)
        if h is None:
            continue
        if not _depends_on_state(h, sym):
            col.problems.append(
                f"{b.key}.h: does not depend on the state ({', '.join(src.states)})"
            )
            continue
        barrier_exprs[b.name] = h
        psi, r = h, 0
        for order_ in range(1, len(src.states) + 2):
            if not all(zero(e) for e in input_gain(psi, sym, g)):
                r = order_
                break
            if order_ <= len(b.rates) - 1:
                psi = drift(psi, sym, f) + sym.param(b.rates[order_ - 1]) * _kappa(psi, b.class_k)
            else:
                psi = drift(psi, sym, f)  # keep differentiating to report the degree
        if r == 0:
            col.problems.append(
                f"{b.key}.h: no input appears in its first {len(src.states) + 1} time "
                "derivatives (relative degree undefined)"
            )
            continue
        if len(b.rates) != r:
            example = ", ".join(f"p{i}_{b.name}" for i in range(1, r + 1))
            col.problems.append(
                f"{b.key}.rate: h has relative degree {r}, so give {r} rate name(s), e.g. "
                f"[{example}], got {list(b.rates)}"
            )
            continue
        grads = [sympy.diff(psi, x) for x in sym.states]
        cert = ExpressionCertificate(
            name=b.name,
            param=b.rates[-1],
            lower_params=tuple(b.rates[:-1]),
            class_k=b.class_k,
            relative_degree=r,
            value_fn=compiled([h]),
            row_fn=compiled([psi, sympy.diff(psi, sym.t), *grads], with_theta=True),
            consts=consts,
        )
        barriers.append(cert)
        p_r = sym.param(b.rates[-1])
        note = f"relative degree {r}, rate{'s' if r > 1 else ''} {', '.join(b.rates)}"
        rows.append(
            Row(
                f"cbf_{b.name}",
                note,
                [-e for e in input_gain(psi, sym, g)],
                drift(psi, sym, f) + p_r * _kappa(psi, b.class_k),
            )
        )
        checks.append((f"{b.key}.h", _row_check(cert)))
    clfs, clf_exprs = [], {}
    for c in src.clfs:
        V = col.parse(f"{c.key}.V", c.V, xnames)
        if V is None:
            continue
        if not _depends_on_state(V, sym):
            col.problems.append(
                f"{c.key}.V: does not depend on the state ({', '.join(src.states)})"
            )
            continue
        clf_exprs[c.name] = V
        grads = [sympy.diff(V, x) for x in sym.states]
        cert = ExpressionCertificate(
            name=c.name,
            param=c.rate,
            lower_params=(),
            class_k="linear",
            relative_degree=1,
            value_fn=compiled([V]),
            row_fn=compiled([V, sympy.diff(V, sym.t), *grads], with_theta=True),
            consts=consts,
        )
        clfs.append(cert)
        rows.append(
            Row(
                f"clf_{c.name}",
                f"rate {c.rate}, slack weight {c.slack_weight:g}",
                input_gain(V, sym, g),
                -drift(V, sym, f) - sym.param(c.rate) * V,
            )
        )
        checks.append((f"{c.key}.V", _row_check(cert)))
    hessian, linear = _cost(src, sym, col, const_values, compiled)
    bounds = _bounds(src, sym, col, compiled, consts)
    reward = None
    if src.reward is not None:
        names = {**sym.table(inputs=True), **barrier_exprs, **clf_exprs}
        expr = col.parse(f"{src.key}.reward", src.reward, names)
        if expr is not None:
            fn = compile_exprs([expr], sym.t, [*sym.states, *sym.inputs], [], sym.constants)
            reward = ExpressionReward(fn, consts)
    if col.problems:
        raise SystemErrors(col.problems)
    dynamics = ExpressionDynamics(
        tuple(src.states),
        tuple(src.inputs),
        compiled(f),
        compiled([g[i, j] for i in range(g.shape[0]) for j in range(g.shape[1])]),
        consts,
    )
    checks[:0] = [(f"{src.key}.f", lambda t, x, th: list(dynamics.f(t, x).T))]
    checks.insert(1, (f"{src.key}.g", lambda t, x, th: list(dynamics.g(t, x).reshape(1, -1).T)))
    if callable(linear):
        checks.append((f"{src.key}.cost", lambda t, x, th: list(linear(t, x).T)))
    if reward is not None:
        checks.append(
            (
                f"{src.key}.reward",
                lambda t, x, th: [reward(t, x, np.zeros((x.shape[0], len(src.inputs))))],
            )
        )
    for b in bounds:
        if callable(b.value):
            checks.append((f"{src.bounds_key}.{b.name}", lambda t, x, th, b=b: [b.rhs(t, x)]))
    return CompiledSystem(
        dynamics,
        tuple(barriers),
        tuple(clfs),
        hessian,
        linear,
        bounds,
        reward,
        tuple(order),
        rows,
        checks,
    )


def _kappa(psi: sympy.Expr, class_k: str) -> sympy.Expr:
    return psi if class_k == "linear" else psi**3


def _row_check(cert: ExpressionCertificate) -> Callable:
    def check(t: float, x: np.ndarray, theta: np.ndarray) -> list[np.ndarray]:
        value, dt, grad = cert.value_and_grads(t, x, theta)
        return [cert.value(t, x), value, dt, *grad.T]

    return check


def _cost(
    src: SystemSource,
    sym: Symbols,
    col: _Collector,
    const_values: Mapping[sympy.Symbol, float],
    compiled: Callable[..., Compiled],
) -> tuple[tuple[tuple[float, ...], ...] | None, Any]:
    """(H, l) of the cost (module docstring); H None for an LP. Default cost: ‖u‖²."""
    key = f"{src.key}.cost"
    if src.cost is None:
        expr = sum((u**2 for u in sym.inputs), sympy.Integer(0))
    else:
        expr = col.parse(key, src.cost, sym.table(inputs=True))
        if expr is None:
            return None, (0.0,) * len(sym.inputs)
    try:
        degree = sympy.Poly(expr, *sym.inputs).total_degree()
    except sympy.PolynomialError:
        col.problems.append(f"{key}: must be a polynomial of degree at most 2 in the inputs")
        return None, (0.0,) * len(sym.inputs)
    if degree > 2:
        col.problems.append(
            f"{key}: has degree {degree} in the inputs; a QP cost is at most quadratic in u"
        )
        return None, (0.0,) * len(sym.inputs)
    H = sympy.hessian(expr, sym.inputs)
    moving = set().union(*(e.free_symbols for e in H)) & {sym.t, *sym.states}
    if moving:
        names = ", ".join(sorted(str(s) for s in moving))
        col.problems.append(
            f"{key}: the quadratic part in u must not depend on t or the state (it depends on "
            f"{names})"
        )
        return None, (0.0,) * len(sym.inputs)
    entries = [_number(e, const_values) for e in H]
    if any(v is None or not np.isfinite(v) for v in entries):
        col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS} (its quadratic part in u)")
        return None, (0.0,) * len(sym.inputs)
    Hn = np.array(entries, dtype=float).reshape(H.shape)
    eig = np.linalg.eigvalsh(0.5 * (Hn + Hn.T)) if Hn.size else np.zeros(0)
    if eig.size and eig.min() < -PSD_TOL * max(1.0, np.abs(eig).max()):
        col.problems.append(
            f"{key}: is not convex in the inputs (its Hessian has eigenvalue {eig.min():.3g})"
        )
        return None, (0.0,) * len(sym.inputs)
    at_zero = {u: 0 for u in sym.inputs}
    lin = [sympy.diff(expr, u).subs(at_zero) for u in sym.inputs]
    hessian = None if not Hn.any() else tuple(tuple(float(v) for v in row) for row in Hn)
    if all(not (e.free_symbols & {sym.t, *sym.states}) for e in lin):
        linear = [_number(e, const_values) for e in lin]
        if any(v is None or not np.isfinite(v) for v in linear):
            col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS} (its linear part in u)")
            return None, (0.0,) * len(sym.inputs)
        return hessian, tuple(float(v) for v in linear)
    fn = compiled(lin)
    consts = tuple(const_values.values())

    def linear_cost(t: Any, x: Any) -> Any:
        return np.stack(fn(t, x, None, consts), -1)

    return hessian, linear_cost


def _bounds(
    src: SystemSource,
    sym: Symbols,
    col: _Collector,
    compiled: Callable[..., Compiled],
    consts: tuple[float, ...],
) -> tuple[BoundRow, ...]:
    """Bound rows of ``{input: (lo, hi)}``: numbers as numbers (±inf: no row), expressions in
    t, x and the constants compiled."""
    names = sym.table(inputs=False)
    rows: list[BoundRow] = []
    given = {name: (lo, hi) for name, lo, hi in src.bounds}
    for j, name in enumerate(src.inputs):
        if name not in given:
            continue
        for side, value, index in (("max", given[name][1], 1), ("min", given[name][0], 0)):
            if not isinstance(value, str):
                if (side == "max" and value == np.inf) or (side == "min" and value == -np.inf):
                    continue
                rows.append(BoundRow(j, name, side, float(value)))
                continue
            expr = col.parse(f"{src.bounds_key}.{name}.{index}", value, names)
            if expr is None:
                continue
            if not expr.free_symbols & {sym.t, *sym.states}:
                number = _number(expr, dict(zip(sym.constants, consts, strict=True)))
                if number is None:
                    key = f"{src.bounds_key}.{name}.{index}"
                    col.problems.append(f"{key}: {NOT_FINITE_WITH_CONSTANTS}")
                    continue
                if not (
                    (side == "max" and number == np.inf) or (side == "min" and number == -np.inf)
                ):
                    rows.append(BoundRow(j, name, side, number))
                continue
            rows.append(BoundRow(j, name, side, ExpressionBound(compiled([expr]), consts)))
    return tuple(rows)


NOT_FINITE_WITH_CONSTANTS = "is not a real number with the constants' values (e.g. 1/M with M = 0)"


def _number(expr: sympy.Expr, const_values: Mapping[sympy.Symbol, float]) -> float | None:
    """The value of an expression free of t and x with the constants' values: a float (±inf
    included), or None when it is not real (complex, NaN, undefined such as 1/0)."""
    value = sympy.sympify(expr).subs(dict(const_values))
    try:
        number = complex(value.evalf())
    except (TypeError, ValueError, ArithmeticError):
        return None
    if number.imag != 0 or np.isnan(number.real):
        return None
    return float(number.real)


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
    "ExpressionCertificate",
    "ExpressionDynamics",
    "SystemErrors",
    "SystemSource",
    "compile_system",
    "complex_safe",
    "nonfinite_at",
]

r"""The generic CBF-CLF-QP controller π_QP(t, x; θ), assembled in standard form (P, q, G, h).

Decision z = (u, δ₁, …, δ_m), one slack per Lyapunov function. With barriers h_i (rate α_i,
class-K function κ_i), Lyapunov functions V_j (rate k_j, slack weight Q_j) and input bounds:

    min_z  ½uᵀH u + l(t, x)ᵀu + Σ_j Q_j δ_j²
    s.t.   ∂ψ_i/∂t + ∇ψ_i·(f + g u) ≥ −α_i κ_i(ψ_i) + ε  (CBF rows, i = 1..N)
           ∂V_j/∂t + ∇V_j·(f + g u) ≤ −k_j V_j + δ_j       (CLF rows, j = 1..m)
           u_j ≤ u_hi,j(t, x),  −u_j ≤ −u_lo,j(t, x)        (bound rows, finite sides only)

ε ≥ 0 is the robustness margin (``margin``; 0 by default): the barrier must rise by ε more than
the class-K bound asks, which leaves room for a true system that differs from the model. With
``margin_param`` set, ε is that entry of θ (a parameter adaptation tunes) instead of a constant.
ψ_i is the barrier itself for relative degree one and the last high-order term ψ_{r−1}(t, x; θ)
of a high-order CBF (:mod:`rfggd_cli.control.certificates`); κ(ψ) = ψ (linear) or ψ³ (cubic).
In the form ½zᵀPz + qᵀz, Gz ≤ h_G:  P = blockdiag(H, 2Q₁, …, 2Q_m), q = (l, 0),

    CBF row:  G = [−∇ψ_i g, 0],        h_G = ∂ψ_i/∂t + ∇ψ_i·f + α_i κ_i(ψ_i) − ε,
    CLF row:  G = [ ∇V_j g, −e_j],     h_G = −∂V_j/∂t − ∇V_j·f − k_j V_j,
    bounds:   G = [±e_j, 0],           h_G = u_hi,j or −u_lo,j.

Norm bounds ‖u_I‖₂ ≤ c_I(t, x) on a group I of inputs (``norm_bounds``) are second-order cones,
not rows of G: the controller is then an SOCP (:mod:`rfggd_cli.socp`), each bound the cone block
s = (c_I, u_I) ∈ Q^{|I|+1} of the standard form A z + s = b, with A = [0; −E_I] and
b = (c_I, 0) (E_I selects the inputs I of z). A **robust** row j (``robust``: a barrier or CLF
row under a worst-case model error of size σ_j(t, x) ≥ 0) asks its margin to cover the error,

    h_G,j − G_j z ≥ σ_j ‖(1, u)‖₂,   the cone block  s = (h_G,j − G_j z, σ_j, σ_j u) ∈ Q^{n_u+2},

A = [G_j; 0; −σ_j E_u], b = (h_G,j, σ_j, 0); the row leaves the linear block for its cone (its
margin e_j = h_G,j − G_j z* and its multiplier are the cone's first entries). Cones are the
norm bounds, then the robust rows; :meth:`CBFCLFQP.cone_blocks` gives them.

H = None and no CLF gives an LP (the car: max u, i.e. l = −1). The constraint margins at the
solution are e = h_G − G z* ≥ 0; writing e_j = C1_j + C2_jᵀu, the u-independent part is
C1_j = h_G,j (paper §V-B, Case 2). θ is ordered as ``param_names``. Functions accept NumPy arrays
(also complex, for complex-step derivatives) or torch tensors: x (B, n_x), θ (B, n_θ), t a float
or (B,); P is a constant NumPy array.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfggd_cli.control.certificates import Certificate
from rfggd_cli.control.dynamics import ControlAffine
from rfggd_cli.control.xp import as_time, namespace

BoundValue = float | Callable[[Any, Any], Any]  # a number, or (t, x (B, n_x)) -> (B,)


@dataclass(frozen=True)
class BoundRow:
    """One input-bound row: ``u[index] ≤ value`` (side ``max``) or ``u[index] ≥ value``
    (side ``min``)."""

    index: int
    name: str  # the input's name
    side: str  # "max" or "min"
    value: BoundValue

    def rhs(self, t: Any, x: Any) -> Any:
        """h_G of the row, shape (B,): u_hi for ``max``, −u_lo for ``min``."""
        v = self.value(t, x) if callable(self.value) else self.value + 0.0 * as_time(t, x)
        return v if self.side == "max" else -v


def bound_rows(
    input_names: tuple[str, ...], bounds: dict[str, tuple[BoundValue, BoundValue]]
) -> tuple[BoundRow, ...]:
    """The rows of ``{input: (lo, hi)}``, in input order (max before min); an infinite side
    (±inf) is no constraint and gets no row."""
    rows = []
    for j, name in enumerate(input_names):
        if name not in bounds:
            continue
        lo, hi = bounds[name]
        if callable(hi) or hi != np.inf:
            rows.append(BoundRow(j, name, "max", hi))
        if callable(lo) or lo != -np.inf:
            rows.append(BoundRow(j, name, "min", lo))
    return tuple(rows)


@dataclass(frozen=True)
class NormBoundRow:
    """One norm bound ‖(u_i)_{i ∈ indices}‖₂ ≤ value: a second-order cone of size
    len(indices) + 1 (module docstring)."""

    indices: tuple[int, ...]
    names: tuple[str, ...]  # the inputs' names
    value: BoundValue

    @property
    def name(self) -> str:
        """``norm_<inputs>``, e.g. ``norm_ax_ay``."""
        return "norm_" + "_".join(self.names)

    def rhs(self, t: Any, x: Any) -> Any:
        """c_I(t, x), shape (B,)."""
        return self.value(t, x) if callable(self.value) else self.value + 0.0 * as_time(t, x)


@dataclass(frozen=True)
class RobustRow:
    """Row ``row`` of G (a barrier or CLF row, in :attr:`CBFCLFQP.row_names` order) made robust
    to a model error of size σ(t, x): h_G − G z ≥ σ ‖(1, u)‖₂ (module docstring)."""

    row: int
    name: str  # the row's name, e.g. ``cbf_headway``
    sigma: BoundValue

    def value(self, t: Any, x: Any) -> Any:
        """σ(t, x), shape (B,)."""
        return self.sigma(t, x) if callable(self.sigma) else self.sigma + 0.0 * as_time(t, x)


@dataclass(frozen=True)
class CBFCLFQP:
    """CBF-CLF-QP builder; see the module docstring for the maths."""

    dynamics: ControlAffine
    barriers: tuple[Certificate, ...]
    clfs: tuple[Certificate, ...] = ()
    cost_hessian: tuple[tuple[float, ...], ...] | None = None  # H (n_u, n_u); None: LP in u
    linear_cost: tuple[float, ...] | Callable[[Any, Any], Any] | None = None  # l or l(t, x)
    slack_weights: tuple[float, ...] = ()  # Q_j, one per CLF
    bounds: tuple[BoundRow, ...] = ()
    norm_bounds: tuple[NormBoundRow, ...] = ()  # second-order cones (module docstring)
    robust: tuple[RobustRow, ...] = ()  # rows whose margin covers σ‖(1, u)‖ (module docstring)
    param_names: tuple[str, ...] = field(default=())
    margin: float = 0.0  # ε in every CBF row (module docstring)
    margin_param: str | None = None  # the θ entry that is ε, when adaptation tunes it
    # compiled(ctrl, t, x, θ) -> (G, h_G, f, g) or None: a scenario's compiled step_data for
    # real float64 arrays, equal to the bit to the generic code (None: use the generic code)
    compiled: Callable[..., Any] | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        names = [c.param for c in self.certificates]
        if not self.param_names:
            object.__setattr__(self, "param_names", tuple(dict.fromkeys(names)))
        needed = [n for c in self.certificates for n in c.params]
        if self.margin_param is not None:
            needed.append(self.margin_param)
        missing = [n for n in needed if n not in self.param_names]
        if missing:
            raise ValueError(f"param_names: expected to contain {missing}, got {self.param_names}")
        n_cert = len(self.barriers) + len(self.clfs)
        rows = [r.row for r in self.robust]
        if any(not 0 <= r < n_cert for r in rows) or len(set(rows)) != len(rows):
            raise ValueError(f"robust: expected distinct barrier or CLF rows, got rows {rows}")
        if len(self.slack_weights) != len(self.clfs):
            raise ValueError(
                f"slack_weights: expected one per CLF ({len(self.clfs)}), "
                f"got {len(self.slack_weights)}"
            )

    @property
    def certificates(self) -> tuple[Certificate, ...]:
        """Barriers, then Lyapunov functions (the order of their QP rows)."""
        return (*self.barriers, *self.clfs)

    @property
    def n_u(self) -> int:
        return self.dynamics.n_u

    @property
    def n_z(self) -> int:
        return self.n_u + len(self.clfs)

    @property
    def row_names(self) -> tuple[str, ...]:
        rows = [f"cbf_{b.name}" for b in self.barriers]
        rows += [f"clf_{c.name}" for c in self.clfs]
        rows += [f"{b.name}_{b.side}" for b in self.bounds]
        return tuple(rows)

    @property
    def n_rows(self) -> int:
        return len(self.row_names)

    def bound_matrix(self) -> np.ndarray:
        """G of the bound rows (n_bounds, n_z): +e_j for ``max`` rows, −e_j for ``min`` rows."""
        rows = np.zeros((len(self.bounds), self.n_z))
        for r, b in enumerate(self.bounds):
            rows[r, b.index] = 1.0 if b.side == "max" else -1.0
        return rows

    def P(self) -> np.ndarray:
        """Constant quadratic cost (n_z, n_z)."""
        P = np.zeros((self.n_z, self.n_z))
        if self.cost_hessian is not None:
            P[: self.n_u, : self.n_u] = np.asarray(self.cost_hessian, dtype=float)
        for j, weight in enumerate(self.slack_weights):
            P[self.n_u + j, self.n_u + j] = 2.0 * weight
        return P

    def q(self, t: Any, x: Any) -> Any:
        """Linear cost (B, n_z): l(t, x) for the inputs, 0 for the slacks."""
        xp = namespace(x)
        zero = xp.zeros_like(x[..., 0])
        if callable(self.linear_cost):
            lin = self.linear_cost(t, x)
            cols = [lin[..., j] + zero for j in range(self.n_u)]
        else:
            cols = [li + zero for li in (self.linear_cost or (0.0,) * self.n_u)]
        return xp.stack(cols + [zero] * len(self.clfs), -1)

    def constraints(self, t: Any, x: Any, theta: Any) -> tuple[Any, Any]:
        """G (B, p, n_z) and h_G (B, p) at (t, x) with parameters θ (B, n_θ)."""
        G, h, _, _ = self.step_data(t, x, theta)
        return G, h

    def step_data(self, t: Any, x: Any, theta: Any) -> tuple[Any, Any, Any, Any]:
        """(G, h_G, f, g) at (t, x): the constraints and the drift f (B, n_x) and input matrix
        g (B, n_x, n_u) they were built from (a rollout steps with the same f and g)."""
        if self.compiled is not None:
            out = self.compiled(self, t, x, theta)
            if out is not None:
                return out
        return self.generic_step_data(t, x, theta)

    def generic_step_data(self, t: Any, x: Any, theta: Any) -> tuple[Any, Any, Any, Any]:
        """:meth:`step_data` by the generic code (NumPy, complex or torch arrays alike), never
        the ``compiled`` hook: the reference the compiled rows are checked against."""
        xp = namespace(x)
        f = self.dynamics.f(t, x)
        g = self.dynamics.g(t, x)
        idx = {n: i for i, n in enumerate(self.param_names)}
        certs = self.certificates
        vals = [c.value_and_grads(t, x, theta) for c in certs]
        dts = xp.stack([v[1] for v in vals], -1)  # (B, m)
        grads = xp.stack([v[2] for v in vals], -2)  # (B, m, n_x)
        kappas = xp.stack([c.kappa(v[0]) for c, v in zip(certs, vals, strict=True)], -1)
        Lf = (grads * f[..., None, :]).sum(-1)  # (B, m)
        Lg = (grads[..., :, :, None] * g[..., None, :, :]).sum(-2)  # (B, m, n_u)
        rates = xp.stack([theta[..., idx[c.param]] for c in certs], -1)
        nb, nv = len(self.barriers), len(self.clfs)
        # CBF rows: −L_g ψ u ≤ ∂ψ/∂t + L_f ψ + α κ(ψ) ;  CLF rows: L_g V u − δ ≤ −∂V/∂t − L_f V − kV
        sign = xp.const([-1.0] * nb + [1.0] * nv, x)
        G_u = Lg * sign[:, None]
        h_G = (dts + Lf + rates * kappas) * (-sign)
        if nb and (self.margin_param is not None or self.margin):
            eps = theta[..., idx[self.margin_param]] if self.margin_param else self.margin
            mask = xp.const([1.0] * nb + [0.0] * nv, x)
            h_G = h_G - (eps * (0.0 * h_G[..., 0] + 1.0))[..., None] * mask
        if nv:
            slack = np.zeros((nb + nv, nv))
            slack[nb + np.arange(nv), np.arange(nv)] = -1.0
            zero = 0.0 * dts[..., :1, None]
            G_u = xp.concat([G_u, xp.const(slack, x) + zero], -1)
        if not self.bounds:
            return G_u, h_G, f, g
        zero = 0.0 * dts[..., :1, None]
        G_b = xp.const(self.bound_matrix(), x) + zero
        h_b = xp.stack([b.rhs(t, x) for b in self.bounds], -1)
        return xp.concat([G_u, G_b], -2), xp.concat([h_G, h_b], -1), f, g

    @property
    def conic(self) -> bool:
        """True when the controller is an SOCP (norm bounds or robust rows), not a QP."""
        return bool(self.norm_bounds or self.robust)

    @property
    def cone_sizes(self) -> tuple[int, ...]:
        """The size of each cone: |I| + 1 per norm bound, then n_u + 2 per robust row."""
        sizes = [len(nb.indices) + 1 for nb in self.norm_bounds]
        return (*sizes, *(self.n_u + 2 for _ in self.robust))

    @property
    def linear_rows(self) -> np.ndarray:
        """Indices of the rows of G that stay linear rows (all but the robust ones)."""
        robust = {r.row for r in self.robust}
        return np.array([j for j in range(self.n_rows) if j not in robust], dtype=int)

    def cone_blocks(self, t: Any, x: Any, G: Any, h: Any) -> tuple[Any, Any]:
        """The cones in standard form, A_c (B, m_c, n_z) and b_c (B, m_c) (m_c = Σ sizes), so
        that s = b_c − A_c z lies in the cones (module docstring), from the rows G (B, p, n_z),
        h (B, p) at (t, x). NumPy arrays, complex ones too (complex-step derivatives)."""
        B = h.shape[0]
        A = np.zeros((B, sum(self.cone_sizes), self.n_z), dtype=np.result_type(G, h, x))
        b = np.zeros((B, A.shape[1]), dtype=A.dtype)
        r = 0
        for nb in self.norm_bounds:
            b[:, r] = nb.rhs(t, x)
            for j, i in enumerate(nb.indices):
                A[:, r + 1 + j, i] = -1.0
            r += len(nb.indices) + 1
        for rr in self.robust:
            sigma = rr.value(t, x)
            A[:, r], b[:, r], b[:, r + 1] = G[:, rr.row], h[:, rr.row], sigma
            for i in range(self.n_u):
                A[:, r + 2 + i, i] = -sigma
            r += self.n_u + 2
        return A, b

    def qp_data(self, t: Any, x: Any, theta: Any) -> tuple[np.ndarray, Any, Any, Any]:
        """(P, q, G, h_G): P constant (n_z, n_z); q (B, n_z); G (B, p, n_z); h_G (B, p)."""
        G, h = self.constraints(t, x, theta)
        return self.P(), self.q(t, x), G, h

r"""The generic CBF-CLF-QP controller π_QP(t, x; θ), assembled in standard form (P, q, G, h).

Decision z = (u, δ) (δ only when a CLF is present). With barriers h_i (rate α_i), an optional
Lyapunov function V (rate k, slack weight Q) and optional input bounds:

    min_z  uᵀR u + lᵀu + Q δ²
    s.t.   ∂h_i/∂t + ∇h_i·(f + g u) ≥ −α_i h_i          (CBF rows, i = 1..N)
           ∂V/∂t  + ∇V·(f + g u)  ≤ −k V + δ            (CLF row)
           u_lo ≤ u ≤ u_hi                               (bound rows)

In the form ½zᵀPz + qᵀz, Gz ≤ h_G:  P = blockdiag(2R, 2Q), q = (l, 0),
    CBF row:  G = [−∇h_i g, 0],   h_G = ∂h_i/∂t + ∇h_i·f + α_i h_i,
    CLF row:  G = [ ∇V g,  −1],   h_G = −∂V/∂t − ∇V·f − k V,
    bounds:   G = [±e_j, 0],       h_G = (u_hi)_j or −(u_lo)_j.
R = 0 and no CLF gives an LP (the car: max u, i.e. l = −1). The constraint margins at the
solution are e = h_G − G z* ≥ 0; writing e_j = C1_j + C2_jᵀu, the u-independent part is
C1_j = h_G,j (paper §V-B, Case 2). θ is ordered as ``param_names``. Functions accept NumPy arrays
or torch tensors (batched x (B, n_x), θ (B, n_θ)); P is a constant NumPy array.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfggd_cli.control.certificates import Certificate
from rfggd_cli.control.dynamics import ControlAffine
from rfggd_cli.control.xp import namespace


@dataclass(frozen=True)
class CBFCLFQP:
    """CBF-CLF-QP builder; see the module docstring for the maths."""

    dynamics: ControlAffine
    barriers: tuple[Certificate, ...]
    clf: Certificate | None = None
    input_cost: tuple[float, ...] | None = None  # diagonal of R; None -> LP in u
    linear_cost: tuple[float, ...] | None = None  # l
    slack_weight: float = 100.0  # Q
    input_bounds: tuple[tuple[float, float], ...] | None = None  # per input (lo, hi)
    param_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        names = [b.param for b in self.barriers] + ([self.clf.param] if self.clf else [])
        if not self.param_names:
            object.__setattr__(self, "param_names", tuple(names))
        missing = [n for n in names if n not in self.param_names]
        if missing:
            raise ValueError(f"param_names: expected to contain {missing}, got {self.param_names}")

    @property
    def n_u(self) -> int:
        return self.dynamics.n_u

    @property
    def n_z(self) -> int:
        return self.n_u + (1 if self.clf is not None else 0)

    @property
    def row_names(self) -> tuple[str, ...]:
        rows = [f"cbf_{b.name}" for b in self.barriers]
        if self.clf is not None:
            rows.append(f"clf_{self.clf.name}")
        if self.input_bounds is not None:
            for name in self.dynamics.input_names[: len(self.input_bounds)]:
                rows += [f"{name}_max", f"{name}_min"]
        return tuple(rows)

    @property
    def n_rows(self) -> int:
        return len(self.row_names)

    def P(self) -> np.ndarray:
        """Constant quadratic cost (n_z, n_z)."""
        P = np.zeros((self.n_z, self.n_z))
        if self.input_cost is not None:
            P[: self.n_u, : self.n_u] = 2.0 * np.diag(self.input_cost)
        if self.clf is not None:
            P[-1, -1] = 2.0 * self.slack_weight
        return P

    def q(self, x: Any) -> Any:
        xp = namespace(x)
        zero = xp.zeros_like(x[..., 0])
        lin = self.linear_cost or (0.0,) * self.n_u
        cols = [li + zero for li in lin] + ([zero] if self.clf is not None else [])
        return xp.stack(cols, -1)

    def constraints(self, t: Any, x: Any, theta: Any) -> tuple[Any, Any]:
        """G (B, p, n_z) and h_G (B, p) at (t, x) with parameters θ (B, n_θ)."""
        xp = namespace(x)
        f = self.dynamics.f(t, x)
        g = self.dynamics.g(t, x)
        idx = {n: i for i, n in enumerate(self.param_names)}
        certs = list(self.barriers) + ([self.clf] if self.clf is not None else [])
        vals = [c.value_and_grads(t, x) for c in certs]
        hs = xp.stack([v[0] for v in vals], -1)  # (B, m)
        dts = xp.stack([v[1] for v in vals], -1)
        grads = xp.stack([v[2] for v in vals], -2)  # (B, m, n_x)
        Lf = (grads * f[..., None, :]).sum(-1)  # (B, m)
        Lg = (grads[..., :, :, None] * g[..., None, :, :]).sum(-2)  # (B, m, n_u)
        rates = xp.stack([theta[..., idx[c.param]] for c in certs], -1)
        nb = len(self.barriers)
        # CBF rows: −L_g h u ≤ ∂h/∂t + L_f h + α h ;  CLF row: L_g V u − δ ≤ −∂V/∂t − L_f V − k V
        sign = xp.const([-1.0] * nb + ([1.0] if self.clf is not None else []), x)
        G_u = Lg * sign[:, None]
        h_G = (dts + Lf + rates * hs) * (-sign)
        if self.clf is not None:
            delta_col = xp.const([0.0] * nb + [-1.0], x) + 0.0 * hs
            G_u = xp.concat([G_u, delta_col[..., None]], -1)
        if self.input_bounds is None:
            return G_u, h_G
        rows, rhs = [], []
        for j, (lo, hi) in enumerate(self.input_bounds):
            e = np.zeros(self.n_z)
            e[j] = 1.0
            rows += [e, -e]
            rhs += [hi, -lo]
        zero = 0.0 * hs[..., :1]
        G_b = xp.const(np.array(rows), x) + zero[..., None]
        h_b = xp.const(rhs, x) + zero
        return xp.concat([G_u, G_b], -2), xp.concat([h_G, h_b], -1)

    def qp_data(self, t: Any, x: Any, theta: Any) -> tuple[np.ndarray, Any, Any, Any]:
        """(P, q, G, h_G): P constant (n_z, n_z); q (B, n_z); G (B, p, n_z); h_G (B, p)."""
        G, h = self.constraints(t, x, theta)
        return self.P(), self.q(x), G, h

r"""Certificates: control barrier functions h(t, x) ≥ 0 and control Lyapunov functions V(t, x).

Each certificate gives ``value(t, x)`` (the function h or V itself) and
``value_and_grads(t, x, theta) -> (ψ, ∂ψ/∂t, ∇ₓψ)`` with shapes (B,), (B,), (B, n_x): the
function whose rate of change the QP row bounds. For a relative-degree-one barrier and for a
Lyapunov function ψ is h (or V) and θ is not used; for a high-order barrier it is the last
high-order term ψ_{r−1}(t, x; θ) (:mod:`rfggd_cli.control.symbolic`). Gradients of the
hand-written certificates are written out analytically (the primal rollout runs in NumPy) and
are checked against finite differences in ``tests/control/test_certificates.py``.
``param`` names the class-K parameter of the certificate's row (α_i for a barrier, k for a
Lyapunov function), ``params`` every parameter the certificate uses; they are keys of
``controller.params``. ``class_k`` is the class-K function κ of the row: ``linear`` (κ(ψ) = ψ)
or ``cubic`` (κ(ψ) = ψ³).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

from rfggd_cli.control.xp import as_time, namespace

CLASS_K = ("linear", "cubic")


class Certificate(ABC):
    """Base class; subclasses implement ``value_and_grads``."""

    name: str
    param: str
    class_k: str = "linear"

    @property
    def params(self) -> tuple[str, ...]:
        """Every parameter the row uses (the rate, and lower-order rates of a high-order CBF)."""
        return (self.param,)

    @abstractmethod
    def value_and_grads(self, t: Any, x: Any, theta: Any = None) -> tuple[Any, Any, Any]:
        """(ψ, ∂ψ/∂t, ∇ₓψ), shapes (B,), (B,), (B, n_x) (module docstring)."""

    def value(self, t: Any, x: Any) -> Any:
        """h(t, x) (or V), shape (B,)."""
        return self.value_and_grads(t, x)[0]

    def kappa(self, psi: Any) -> Any:
        """The class-K function of the row: ψ (linear) or ψ³ (cubic)."""
        return psi if self.class_k == "linear" else psi * psi * psi


@dataclass(frozen=True)
class AffineBarrier(Certificate):
    """h(t, x) = wᵀx + c₀ + c₁ t (the car's h₁ = x − t and h₂ = 1 + c t − x)."""

    name: str
    param: str
    w: tuple[float, ...]
    c0: float = 0.0
    c1: float = 0.0

    def value_and_grads(self, t, x, theta=None):
        xp = namespace(x)
        w = xp.const(self.w, x)
        grad = 0.0 * x + w
        h = (x * w).sum(-1) + self.c0 + self.c1 * t
        return h, 0.0 * h + self.c1, grad


def _squared_distance(t, x, dims, center, n_x):
    """(‖p − c‖², 0, ∇ₓ = 2(p − c) on ``dims``) for the position p = x[dims]."""
    xp = namespace(x)
    zero = xp.zeros_like(as_time(t, x))
    diffs = [x[..., d] - c for d, c in zip(dims, center, strict=True)]
    cols = [zero] * n_x
    for d, dd in zip(dims, diffs, strict=True):
        cols[d] = 2.0 * dd
    return sum(dd * dd for dd in diffs), zero, xp.stack(cols, -1)


@dataclass(frozen=True)
class DiskObstacle(Certificate):
    """h(x) = ‖p − o‖² − r² for the position p = x[dims] and a static disc (centre o, radius r)."""

    name: str
    param: str
    center: tuple[float, ...]
    radius: float
    n_x: int
    dims: tuple[int, ...] = (0, 1)

    def value_and_grads(self, t, x, theta=None):
        d2, zero, grad = _squared_distance(t, x, self.dims, self.center, self.n_x)
        return d2 - self.radius**2, zero, grad


def _relative(x):
    """Leader-follower geometry: d = p_L − p_F, s, and ∇s over (x, y, ψ, x_L, y_L)."""
    xp = namespace(x)
    dx = x[..., 3] - x[..., 0]
    dy = x[..., 4] - x[..., 1]
    s2 = dx * dx + dy * dy
    s = xp.sqrt(s2)
    return xp, dx, dy, s2, s


@dataclass(frozen=True)
class DistanceBarrier(Certificate):
    """Normalised distance barriers of the leader-follower (the scenario's module docstring).

    kind ``max``: h₁ = (s_max² − s²)/(s_max² − s_min²);  kind ``min``: h₂ = (s² − s_min²)/(…),
    with s = ‖p_L − p_F‖ and ∇s² = 2(−d_x, −d_y, 0, d_x, d_y).
    """

    name: str
    param: str
    kind: str
    s_min: float
    s_max: float

    def value(self, t, x):
        dx = x[..., 3] - x[..., 0]
        dy = x[..., 4] - x[..., 1]
        s2 = dx * dx + dy * dy
        den = self.s_max**2 - self.s_min**2
        return (self.s_max**2 - s2) / den if self.kind == "max" else (s2 - self.s_min**2) / den

    def value_and_grads(self, t, x, theta=None):
        xp, dx, dy, s2, _ = _relative(x)
        den = self.s_max**2 - self.s_min**2
        sign = -1.0 if self.kind == "max" else 1.0
        h = (self.s_max**2 - s2) / den if self.kind == "max" else (s2 - self.s_min**2) / den
        zero = xp.zeros_like(dx)
        k = 2.0 * sign / den
        grad = xp.stack([-k * dx, -k * dy, zero, k * dx, k * dy], -1)
        return h, zero, grad


@dataclass(frozen=True)
class FieldOfViewBarrier(Certificate):
    """h₃ = (cos β − cos(φ/2)) / (1 − cos(φ/2)), cos β = (d_x cos ψ + d_y sin ψ)/s, φ the FoV.

    ∂cos β/∂d_x = cos ψ/s − c d_x/s³, ∂cos β/∂d_y = sin ψ/s − c d_y/s³,
    ∂cos β/∂ψ = (−d_x sin ψ + d_y cos ψ)/s, with c = d_x cos ψ + d_y sin ψ; ∂/∂p_F = −∂/∂d.
    """

    name: str
    param: str
    fov_deg: float

    def value(self, t, x):
        xp, dx, dy, _, s = _relative(x)
        psi = x[..., 2]
        half = math.cos(math.radians(self.fov_deg) / 2.0)
        cos_beta = (dx * xp.cos(psi) + dy * xp.sin(psi)) / s
        return (cos_beta - half) / (1.0 - half)

    def value_and_grads(self, t, x, theta=None):
        xp, dx, dy, _, s = _relative(x)
        psi = x[..., 2]
        cp_, sp_ = xp.cos(psi), xp.sin(psi)
        c = dx * cp_ + dy * sp_
        cos_beta = c / s
        half = math.cos(math.radians(self.fov_deg) / 2.0)
        scale = 1.0 / (1.0 - half)
        h = (cos_beta - half) * scale
        s3 = s * s * s
        ddx = cp_ / s - c * dx / s3
        ddy = sp_ / s - c * dy / s3
        dpsi = (-dx * sp_ + dy * cp_) / s
        zero = xp.zeros_like(s)
        grad = xp.stack([-ddx, -ddy, dpsi, ddx, ddy], -1) * scale
        return h, zero, grad


@dataclass(frozen=True)
class DistanceLyapunov(Certificate):
    """V = (s − s_d)², ∇V = 2(s − s_d)∇s with ∇s = (−d_x, −d_y, 0, d_x, d_y)/s."""

    name: str
    param: str
    s_d: float

    def value_and_grads(self, t, x, theta=None):
        xp, dx, dy, _, s = _relative(x)
        e = s - self.s_d
        V = e * e
        k = 2.0 * e / s
        zero = xp.zeros_like(s)
        grad = xp.stack([-k * dx, -k * dy, zero, k * dx, k * dy], -1)
        return V, zero, grad


@dataclass(frozen=True)
class SmoothMinReward:
    """r(t, x, u) = −(1/ρ) log Σ_i exp(−ρ h_i(t, x)), the smooth minimum of the barriers."""

    barriers: tuple[Certificate, ...]
    rho: float = 10.0

    def __call__(self, t, x, u):
        xp = namespace(x)
        hs = xp.stack([b.value(t, x) for b in self.barriers], -1)
        return -xp.logsumexp(-self.rho * hs, -1) / self.rho


@dataclass(frozen=True)
class GoalLyapunov(Certificate):
    """V(x) = ‖p − p_goal‖² for the position p = x[dims]; ∇V = 2(p − p_goal)."""

    name: str
    param: str
    goal: tuple[float, ...]
    n_x: int
    dims: tuple[int, ...] = (0, 1)

    def value_and_grads(self, t, x, theta=None):
        return _squared_distance(t, x, self.dims, self.goal, self.n_x)

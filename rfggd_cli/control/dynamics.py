r"""Control-affine dynamics ẋ = f(t, x) + g(t, x) u, stepped by explicit Euler.

    x_{k+1} = x_k + Δt (f(t_k, x_k) + g(t_k, x_k) u_k),    t_k = t_0 + k Δt.

Shapes: x (B, n_x), u (B, n_u), f (B, n_x), g (B, n_x, n_u). Every function works on NumPy
arrays and on torch tensors (see :mod:`rfggd_cli.control.xp`). Uncontrolled exogenous agents
(the leader of the leader-follower scenario) are extra state coordinates with g = 0 and a known
velocity in f, so that their motion enters the barrier conditions through ∇h · f.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from rfggd_cli.control.xp import as_time, namespace


class ControlAffine(ABC):
    """Base class: subclasses set ``n_x``, ``n_u``, names, and implement ``f`` and ``g``."""

    n_x: int
    n_u: int
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]

    @abstractmethod
    def f(self, t: Any, x: Any) -> Any:
        """The drift f(t, x), shape (B, n_x)."""

    @abstractmethod
    def g(self, t: Any, x: Any) -> Any:
        """The input matrix g(t, x), shape (B, n_x, n_u)."""

    def step(self, t: Any, x: Any, u: Any, dt: float) -> Any:
        """One explicit Euler step; u (B, n_u)."""
        g = self.g(t, x)
        gu = (g * u[..., None, :]).sum(-1)
        return x + dt * (self.f(t, x) + gu)


@dataclass(frozen=True)
class SingleIntegrator(ControlAffine):
    """ẋ = u in ``dim`` dimensions (the car is dim = 1)."""

    dim: int = 1

    @property
    def n_x(self) -> int:  # type: ignore[override]
        return self.dim

    @property
    def n_u(self) -> int:  # type: ignore[override]
        return self.dim

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("x",) if self.dim == 1 else tuple(f"x{i + 1}" for i in range(self.dim))

    @property
    def input_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("u",) if self.dim == 1 else tuple(f"u{i + 1}" for i in range(self.dim))

    def f(self, t: Any, x: Any) -> Any:
        return namespace(x).zeros_like(x)

    def g(self, t: Any, x: Any) -> Any:
        xp = namespace(x)
        return 0.0 * x[..., None] + xp.const(np.eye(self.dim), x)


@dataclass(frozen=True)
class UnicycleWithLeader(ControlAffine):
    """Follower unicycle (x, y, ψ) with inputs (v, ω), plus a leader point (x_L, y_L).

    ẋ = v cos ψ, ẏ = v sin ψ, ψ̇ = ω;  ẋ_L = v_Lx,  ẏ_L = A sin(2π f_L t)  (known, uncontrolled).
    """

    leader_speed_x: float = 1.0
    leader_amplitude_y: float = 12.0
    leader_frequency: float = 2.0

    n_x = 5
    n_u = 2
    state_names = ("x", "y", "psi", "leader_x", "leader_y")
    input_names = ("v", "omega")

    def leader_velocity(self, t: Any, x: Any) -> tuple[Any, Any]:
        xp = namespace(x)
        tt = as_time(t, x)
        vx = self.leader_speed_x + 0.0 * tt
        vy = self.leader_amplitude_y * xp.sin(2.0 * math.pi * self.leader_frequency * tt)
        return vx, vy

    def f(self, t: Any, x: Any) -> Any:
        xp = namespace(x)
        vx, vy = self.leader_velocity(t, x)
        zero = 0.0 * vx
        return xp.stack([zero, zero, zero, vx, vy], -1)

    def g(self, t: Any, x: Any) -> Any:
        xp = namespace(x)
        psi = x[..., 2]
        zero = 0.0 * psi
        col_v = xp.stack([xp.cos(psi), xp.sin(psi), zero, zero, zero], -1)
        col_w = xp.const([0.0, 0.0, 1.0, 0.0, 0.0], x) + zero[..., None]
        return xp.stack([col_v, col_w], -1)

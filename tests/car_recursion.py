"""Independent closed form of the car's closed loop (NumPy), for heatmap and reference checks.

The LP max u s.t. 1 − a h₁ ≤ u ≤ c + b h₂ is feasible iff 1 − a h₁ ≤ c + b h₂, and then
u = c + b h₂; x_{k+1} = x_k + Δt u_k with h₁ = x − t, h₂ = 1 + c t − x, t_k = kΔt.
"""

from __future__ import annotations

import numpy as np


def car_time_to_infeasibility(a, b, *, x0=0.5, c=0.3, dt=0.01, steps=150) -> np.ndarray:
    """Vectorised over arrays a, b (same shape): first infeasible step (steps if none)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    x = np.full(a.shape, float(x0))
    tti = np.full(a.shape, steps)
    alive = np.ones(a.shape, dtype=bool)
    for k in range(steps):
        t = k * dt
        h1, h2 = x - t, 1 + c * t - x
        lo, hi = 1 - a * h1, c + b * h2
        fail = alive & (lo > hi)
        tti[fail] = k
        alive &= ~fail
        x = np.where(alive, x + dt * hi, x)
    return tti

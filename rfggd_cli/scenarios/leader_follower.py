r"""Leader-follower (paper Example 1 and §VI-B; constants in DESIGN.md §5).

State x = (x_F, y_F, ψ, x_L, y_L): a unicycle follower with input u = (v, ω) and a leader point
moving with the known velocity (1, 12 sin(4π t)) m/s (Euler-stepped with the follower). With
s = ‖p_L − p_F‖ and s_d = (s_min + s_max)/2:

    h₁ = (s_max² − s²)/(s_max² − s_min²)   (α₁, keep within range)
    h₂ = (s² − s_min²)/(s_max² − s_min²)   (α₂, keep a minimum distance)
    h₃ = (cos β − cos(φ/2))/(1 − cos(φ/2)) (α₃, keep the leader in the field of view φ)
    V  = (s − s_d)²                          (k, with slack δ of weight Q)

    π(t, x; θ) = argmin ‖u‖² + Q δ² s.t. the three CBF rows and the CLF row (and input bounds
    if configured),  r_t = −(1/ρ) log Σ_i exp(−ρ h_i)   (smooth minimum of the barriers).

The leader's known velocity enters the conditions as ∂h/∂t: with the leader position carried as
uncontrolled state coordinates (g = 0, f = v_L(t)), ∇_{p_L}h · v_L(t) is exactly the ∂h/∂t of the
time-varying barrier h(t, p_F) = h(p_F, p_L(t)), and the Euler step moves the leader after the
follower, as DESIGN.md §5 asks.
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.certificates import (
    DistanceBarrier,
    DistanceLyapunov,
    FieldOfViewBarrier,
    SmoothMinReward,
)
from rfggd_cli.control.dynamics import UnicycleWithLeader
from rfggd_cli.scenarios.base import Scenario, rate_bounds

PARAMS = ("k", "alpha1", "alpha2", "alpha3")


def leader_follower_scenario(
    *,
    dt: float = 0.01,
    params: dict[str, float] | None = None,
    follower_start: tuple[float, float, float] = (0.0, 0.2, 0.0),
    leader_start: tuple[float, float] = (1.0, 0.0),
    leader_speed_x: float = 1.0,
    leader_amplitude_y: float = 12.0,
    leader_frequency: float = 2.0,
    fov_deg: float = 60.0,
    s_min: float = 0.3,
    s_max: float = 3.0,
    slack_weight: float = 100.0,
    reward_rho: float = 10.0,
    input_bounds: dict[str, tuple[float, float]] | None = None,
) -> Scenario:
    """The leader-follower scenario; ``params`` default to k = 0.1, α₁ = α₂ = α₃ = 0.15."""
    theta = {"k": 0.1, "alpha1": 0.15, "alpha2": 0.15, "alpha3": 0.15, **(params or {})}
    h1 = DistanceBarrier(name="h1", param="alpha1", kind="max", s_min=s_min, s_max=s_max)
    h2 = DistanceBarrier(name="h2", param="alpha2", kind="min", s_min=s_min, s_max=s_max)
    h3 = FieldOfViewBarrier(name="h3", param="alpha3", fov_deg=fov_deg)
    clf = DistanceLyapunov(name="V", param="k", s_d=0.5 * (s_min + s_max))
    dyn = UnicycleWithLeader(leader_speed_x, leader_amplitude_y, leader_frequency)
    bounds = None
    if input_bounds:
        inf = float("inf")
        bounds = tuple(tuple(input_bounds.get(n, (-inf, inf))) for n in dyn.input_names)
        bounds = _finite_bounds(bounds)
    ctrl = CBFCLFQP(
        dynamics=dyn,
        barriers=(h1, h2, h3),
        clf=clf,
        input_cost=(1.0, 1.0),
        slack_weight=slack_weight,
        input_bounds=bounds,
        param_names=PARAMS,
    )
    x0 = np.array([*follower_start, *leader_start], dtype=float)
    return Scenario(
        name="leader_follower",
        controller=ctrl,
        dt=dt,
        x0=x0,
        theta0=np.array([theta[n] for n in PARAMS], dtype=float),
        bounds=rate_bounds(PARAMS, dt),
        reward=SmoothMinReward(barriers=(h1, h2, h3), rho=reward_rho),
        info={"fov_deg": fov_deg, "s_min": s_min, "s_max": s_max, "s_d": 0.5 * (s_min + s_max)},
    )


def _finite_bounds(bounds):
    """Input bounds with an infinite side replaced by a large finite one (1e6): a bound row
    must have finite data; such a row is never active."""
    return tuple((max(lo, -1e6), min(hi, 1e6)) for lo, hi in bounds)

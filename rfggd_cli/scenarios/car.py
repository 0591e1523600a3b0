r"""Car with a shrinking safe set (paper Example 2; constants in DESIGN.md §5).

1-D single integrator ẋ = u between a rear vehicle at t (speed 1) and a front vehicle at 1 + c t:

    h₁ = x − t       (rear, rate a),      h₂ = 1 + c t − x   (front, rate b),
    π(t, x; a, b) = argmax u  s.t.  ḣ₁ ≥ −a h₁,  ḣ₂ ≥ −b h₂      (an LP),

i.e. 1 − a h₁ ≤ u ≤ c + b h₂. The LP is feasible iff a h₁ + b h₂ ≥ 1 − c. The gap h₁ + h₂ =
1 − (1 − c) t closes at t = 1/(1 − c); with a, b ≤ 1/Δt the longest feasible run for c = 0.3 and
Δt = 0.01 is 142 steps. Built from the generic pieces (dynamics, barriers, CBF-CLF-QP builder).
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.certificates import AffineBarrier
from rfggd_cli.control.dynamics import SingleIntegrator
from rfggd_cli.scenarios.base import Scenario, rate_bounds

PARAMS = ("a", "b")


def car_controller(c: float) -> CBFCLFQP:
    """The car's CBF-LP for front-vehicle speed c."""
    rear = AffineBarrier(name="h1", param="a", w=(1.0,), c0=0.0, c1=-1.0)
    front = AffineBarrier(name="h2", param="b", w=(-1.0,), c0=1.0, c1=c)
    return CBFCLFQP(
        dynamics=SingleIntegrator(1),
        barriers=(rear, front),
        linear_cost=(-1.0,),
        param_names=PARAMS,
    )


def car_scenario(
    *, x0: float = 0.5, c: float = 0.3, dt: float = 0.01, a: float = 3.0, b: float = 1.0
) -> Scenario:
    """The car scenario with rates a, b in 1/s."""
    return Scenario(
        name="car",
        controller=car_controller(c),
        dt=dt,
        x0=np.array([x0]),
        theta0=np.array([a, b], dtype=float),
        bounds=rate_bounds(PARAMS, dt),
        info={
            "c": c,
            "x0": x0,
            "gap_closes_at": 1.0 / (1.0 - c),
            "max_feasible_steps": max_feasible_steps(c, dt),
        },
        extras=lambda t, x: {"rear": t, "front": 1.0 + c * t},
    )


def max_feasible_steps(c: float, dt: float) -> int:
    """The longest feasible run over 0 ≤ a, b ≤ 1/Δt: ⌊1/((1 − c) Δt)⌋ steps (142 for c = 0.3).

    With a = b = 1/Δt the first step puts the car on the front boundary (h₂ = 0) and keeps it
    there, so h₁ equals the gap 1 − (1 − c) t_k; step k is feasible iff a h₁ ≥ 1 − c, i.e.
    k ≤ 1/((1 − c)Δt) − 1. Smaller rates only shrink the feasible set of the LP.
    """
    return int(np.floor(1.0 / ((1.0 - c) * dt) + 1e-9))

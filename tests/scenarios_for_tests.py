"""A 2-D single integrator reaching a goal past two disc obstacles (CBF-CLF-QP, θ = (α₁, α₂, k))."""

from __future__ import annotations

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.certificates import DiskObstacle, GoalLyapunov, SmoothMinReward
from rfggd_cli.control.dynamics import SingleIntegrator
from rfggd_cli.scenarios.base import Scenario, rate_bounds


def obstacles_2d(dt: float = 0.02) -> Scenario:
    o1 = DiskObstacle(name="obs1", param="alpha1", center=(1.0, 0.15), radius=0.4, n_x=2)
    o2 = DiskObstacle(name="obs2", param="alpha2", center=(2.0, -0.2), radius=0.35, n_x=2)
    clf = GoalLyapunov(name="goal", param="k", goal=(3.0, 0.0), n_x=2)
    ctrl = CBFCLFQP(
        dynamics=SingleIntegrator(2),
        barriers=(o1, o2),
        clf=clf,
        input_cost=(1.0, 1.0),
        slack_weight=10.0,
        param_names=("alpha1", "alpha2", "k"),
    )
    names = ctrl.param_names
    return Scenario(
        name="obstacles_2d",
        controller=ctrl,
        dt=dt,
        x0=np.array([0.0, 0.0]),
        theta0=np.array([1.0, 1.5, 2.0]),
        bounds=rate_bounds(names, dt),
        reward=SmoothMinReward(barriers=(o1, o2), rho=5.0),
    )

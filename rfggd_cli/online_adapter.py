"""Online RFGGD in your own loop: :class:`OnlineAdapter`, one call per control step.

Before every call's control step θ is adapted on a look-ahead of the controller's own model
from the state you measured (:class:`rfggd_cli.online.OnlineLoop`, paper §VI-B), then
u = π_QP(t, x; θ) is returned with the θ and the :class:`~rfggd_cli.controller.StepInfo` of
its QP.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from rfggd_cli.controller import Controller, StepInfo
from rfggd_cli.errors import ControllerInputError, suggest

DEFAULT_HORIZON = 20  # OnlineAdapter's look-ahead where the config sets none


class OnlineAdapter:
    """Online RFGGD in your own loop: before every control step, θ is adapted on a look-ahead
    of ``horizon`` steps of the controller's own model from the measured state (paper §VI-B;
    :class:`rfggd_cli.online.OnlineLoop`), then u = π_QP(t, x; θ) is returned::

        adapter = OnlineAdapter(ctrl, horizon=20)
        u, theta, info = adapter.step(t, x)

    θ, the trust radius and the look-ahead are kept inside between calls (:meth:`reset` starts
    over from the controller's θ). ``settings``: fields of
    :class:`~rfggd_cli.adapt.settings.AdaptSettings` (``trust_radius``, ``starts``,
    ``max_updates_per_step``, ``replan_every``, …) over those of the controller's config (its
    ``adaptation`` block), or the defaults; ``horizon``: the look-ahead in steps (None: the
    config's ``adaptation.horizon`` when it is set, else ``DEFAULT_HORIZON``). Times are the
    model's control steps, t = t₀ + k·Δt."""

    def __init__(self, controller: Controller, horizon: int | None = None, **settings: Any) -> None:
        from rfggd_cli.adapt.settings import AdaptSettings
        from rfggd_cli.online import OnlineLoop

        base = controller.config.adapt_settings() if controller.config else AdaptSettings()
        unknown = [k for k in settings if k not in AdaptSettings.__dataclass_fields__]
        if unknown:
            fields = list(AdaptSettings.__dataclass_fields__)
            raise ControllerInputError(
                f"settings: unknown setting {unknown[0]!r}{suggest(unknown[0], fields)}; "
                f"known: {', '.join(fields)}"
            )
        if horizon is None:  # the config's look-ahead (its shipped online settings), else 20
            shipped = controller.config.adaptation.horizon if controller.config else 0
            horizon = shipped or DEFAULT_HORIZON
        if int(horizon) < 0:
            raise ControllerInputError(f"horizon: expected a number of steps >= 0, got {horizon}")
        from rfggd_cli.config.limits import horizon_problem

        dyn = controller.scenario.dynamics
        problem = horizon_problem("horizon", int(horizon), dyn.n_x, dyn.n_u, controller.theta.size)
        if problem is not None:
            raise ControllerInputError(problem)
        self.controller, self.horizon = controller, int(horizon)
        self.settings = replace(base, **settings)
        self.loop = OnlineLoop(controller.scenario, self.horizon, self.settings,
                               controller.theta)  # fmt: skip

    def reset(self) -> None:
        """Start over: the controller's θ, the initial trust radius, no look-ahead."""
        self.loop.reset()

    @property
    def theta(self) -> np.ndarray:
        """The current θ (n_θ,), in ``controller.param_names`` order."""
        return self.loop.theta.copy()

    def step(
        self, t: float, x: Any, signals: Mapping[str, float] | None = None
    ) -> tuple[np.ndarray, np.ndarray, StepInfo]:
        """u (n_u,), the θ it was computed with (n_θ,) and the :class:`StepInfo` of its QP, at
        control step t (s) from the measured state x (n_x,)."""
        ctrl, sc = self.controller, self.controller.scenario
        X = ctrl._states(x, signals, batch=False)[0]
        k = round((float(t) - sc.t0) / sc.dt)
        if k < 0 or abs(sc.t0 + k * sc.dt - float(t)) > 1e-6 * sc.dt:
            raise ControllerInputError(
                f"t: {t} is not a control step of this model (t0 + k*dt, t0 = {sc.t0}, "
                f"dt = {sc.dt})"
            )
        theta, one, b = self.loop.step(k, X)
        info = ctrl._info_of(
            int(one.status[0, b]), one.G[0, b], one.C1[0, b], one.z[0, b], one.active[0, b], theta
        )  # fmt: skip (step 0 of the applied rollout)
        return one.z[0, b, : ctrl.n_u].copy(), theta.copy(), info


__all__ = ["DEFAULT_HORIZON", "OnlineAdapter"]

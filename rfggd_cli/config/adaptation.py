"""The ``adaptation:`` block: which method adapts θ, how, and robust RFGGD's settings.

The defaults are those of :class:`~rfggd_cli.adapt.settings.AdaptSettings` and
:class:`~rfggd_cli.adapt.settings.RobustSettings` (written there once); the method names come
from the table of methods (:mod:`rfggd_cli.adapt.registry`).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, StrictFloat, field_validator, model_validator

from rfggd_cli.adapt.registry import ALIASES, canonical, entry, is_rfggd, method_names
from rfggd_cli.adapt.settings import OBJECTIVES, VARIANTS, AdaptSettings, RobustSettings
from rfggd_cli.config.base import ConfigModel, NonNegInt, PositiveFloat, PositiveInt
from rfggd_cli.errors import suggest

DEFAULT = AdaptSettings()
ROBUST = RobustSettings()


class RobustConfig(ConfigModel):
    """Robust RFGGD: adapt θ on ``samples`` sampled systems at once, ascending the ``worst``
    sample or the ``q``-quantile (``objective: quantile``); steps and starts are verified on
    ``verify`` fresh samples (a batched rollout, no sensitivities: cheap); ``starts`` Sobol
    points are ranked on the samples before the local iterations (default: ``adaptation.starts``).
    """

    samples: PositiveInt = ROBUST.samples
    objective: Literal[OBJECTIVES] = ROBUST.objective  # type: ignore[valid-type]
    q: Annotated[StrictFloat, Field(gt=0, lt=1)] = ROBUST.q
    iterations: NonNegInt = ROBUST.iterations
    verify: PositiveInt = ROBUST.verify
    starts: NonNegInt | None = ROBUST.starts

    def settings(self) -> RobustSettings:
        """The validated block as the settings robust RFGGD takes."""
        return RobustSettings(**self.model_dump())


MODES = ("offline", "online")  # adaptation.mode


class AdaptationConfig(ConfigModel):
    """How θ is adapted.

    ``mode: offline`` iterates RFGGD (at most ``iterations`` iterations) on the whole horizon
    from x₀, then runs the closed loop with the final θ; ``starts: N`` first draws N parameter
    vectors (scrambled Sobol, log-scaled for rates) and refines the best ``refine`` of them.
    ``mode: online`` adapts before every control step on a look-ahead of ``horizon`` steps
    (H = 0: constant θ), with up to ``max_updates_per_step`` Case-2 updates while the look-ahead
    is infeasible, and the reward (Case-1) update only at every ``replan_every``-th step (a long
    look-ahead paid for rarely; θ's look-ahead is shifted one step at a time in between and any
    infeasibility it shows is adapted at once); ``horizon`` is ignored offline, ``iterations``
    online. Without ``mode`` the
    scenario's default applies (``rfggd scenarios`` lists it; ``rfggd validate`` shows it).
    ``method`` names a registered method (``rfggd`` and its variants ``rfggd_paper``,
    ``rfggd_unconstrained``; the black-box baselines ``grid``, ``random``, ``cmaes``,
    ``optuna``; ``constant`` or ``none``); ``budget`` caps an offline method's cost in rollouts
    (default: unlimited for RFGGD, whose ``iterations`` end it, ``DEFAULT_BUDGET`` for the
    others). Online adaptation is RFGGD's. Trust-region radii are in parameter units (1/s).
    The key order is the order of ``rfggd validate``'s output.
    """

    method: str = "none"
    mode: Literal[MODES] | None = None  # type: ignore[valid-type]
    variant: Literal[VARIANTS] = DEFAULT.variant  # type: ignore[valid-type]
    iterations: NonNegInt = DEFAULT.iterations
    horizon: NonNegInt = 0
    starts: NonNegInt = DEFAULT.starts
    refine: PositiveInt = DEFAULT.refine
    max_updates_per_step: PositiveInt = DEFAULT.max_updates_per_step
    replan_every: PositiveInt = DEFAULT.replan_every
    budget: PositiveInt | None = None
    robust: RobustConfig | None = None
    trust_radius: PositiveFloat = DEFAULT.trust_radius
    trust_radius_min: PositiveFloat = DEFAULT.trust_radius_min
    trust_radius_max: PositiveFloat = DEFAULT.trust_radius_max
    grow: Annotated[StrictFloat, Field(gt=1)] = DEFAULT.grow
    shrink: Annotated[StrictFloat, Field(gt=0, lt=1)] = DEFAULT.shrink
    learning_rate: PositiveFloat = DEFAULT.learning_rate
    paper_box: PositiveFloat = DEFAULT.paper_box

    @field_validator("method")
    @classmethod
    def _check_method(cls, value: str) -> str:
        known = [*method_names(), *ALIASES]
        if value not in known:
            raise ValueError(
                f"expected one of {', '.join(known)}, got {value!r}{suggest(value, known)}"
            )
        return value

    def uses_rfggd(self) -> bool:
        """Whether the method is RFGGD (one of its variants)."""
        return is_rfggd(self.method)

    def is_online(self) -> bool:
        """Whether θ is adapted online: RFGGD with ``mode: online`` (H = 0 included)."""
        return self.uses_rfggd() and self.mode == "online"

    def is_constant(self) -> bool:
        """Whether θ is kept constant (``method: constant``, or its other name ``none``)."""
        return canonical(self.method) == "constant"

    def rollout_budget(self) -> float:
        """The rollouts an offline run may spend: ``budget``, else the method's default
        (unlimited for RFGGD, whose ``iterations`` end it)."""
        return self.budget if self.budget is not None else entry(self.method).default_budget

    def settings(self, *, seed: int, backend: str) -> AdaptSettings:
        """The block as the settings every method takes (the variant the method fixes, if it
        fixes one), with the config's ``seed`` and QP ``backend``."""
        values = {name: getattr(self, name) for name in AdaptSettings.__dataclass_fields__
                  if name not in ("seed", "backend")}  # fmt: skip
        values["variant"] = entry(self.method).variant or self.variant
        return AdaptSettings(**values, seed=seed, backend=backend)

    @model_validator(mode="after")
    def _check_radii(self) -> AdaptationConfig:
        if not self.trust_radius_min <= self.trust_radius <= self.trust_radius_max:
            raise ValueError(
                "expected trust_radius_min <= trust_radius <= trust_radius_max, got "
                f"{self.trust_radius_min:g}, {self.trust_radius:g}, {self.trust_radius_max:g}"
            )
        return self


__all__ = ["MODES", "AdaptationConfig", "RobustConfig"]

"""The settings of the adaptation methods, with their defaults (the one place they are written).

:class:`AdaptSettings` is what every method receives (RFGGD reads all of it, a black-box method
its seed and backend); :class:`RobustSettings` those of robust RFGGD. The config's
``adaptation:`` block (:mod:`rfggd_cli.config.adaptation`) takes its defaults from here and adds
the validation of user input; ``ExperimentConfig.adapt_settings()`` turns a validated block into
these. This module imports nothing, so that reading a config imports none of the solvers.
"""

from __future__ import annotations

from dataclasses import dataclass

VARIANTS = ("verified", "paper", "unconstrained")  # adaptation.variant: see rfggd_cli.adapt.rfggd
# the budget's charge for one sensitivity pass, in rollouts, unless given (rfggd_cli.adapt.method),
# and the name that asks for its measured wall time instead (rfggd compare --sensitivity-cost)
SENSITIVITY_COST = 1.0
MEASURED = "measured"
OBJECTIVES = ("worst", "quantile")  # adaptation.robust.objective: see rfggd_cli.adapt.robust


@dataclass(frozen=True)
class AdaptSettings:
    """Settings of RFGGD (the ``adaptation:`` block); radii are in the units of θ (1/s).

    variant: ``verified`` (trust region, every step re-rolled), ``paper`` or ``unconstrained``;
    iterations: offline iterations; trust_radius, _min, _max: the box ‖d‖∞ ≤ Δ and its limits;
    grow, shrink: Δ after an accepted, a rejected step; learning_rate, paper_box: β and the LP
    box of the paper's update; starts, refine: Sobol starts and how many are refined;
    max_updates_per_step: online Case-2 updates per control step; replan_every: online, the
    Case-1 (reward) update at every N-th control step only (an infeasible look-ahead is adapted
    at once, at every step); seed: of the starts and the seeded methods; backend: the QP backend
    of every rollout (``controller.backend``).
    """

    variant: str = "verified"
    iterations: int = 20
    trust_radius: float = 5.0
    trust_radius_min: float = 1e-3
    trust_radius_max: float = 100.0
    grow: float = 2.0
    shrink: float = 0.5
    learning_rate: float = 0.01
    paper_box: float = 100.0
    starts: int = 0
    refine: int = 3
    max_updates_per_step: int = 1
    replan_every: int = 1
    seed: int = 0
    backend: str = "fast"

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant: expected one of {VARIANTS}, got {self.variant!r}")


@dataclass(frozen=True)
class RobustSettings:
    """Robust RFGGD (``adaptation.robust``): ``samples`` sampled systems per gradient set, the
    ``worst`` sample or the ``q``-quantile ascended (``objective``), ``iterations`` local steps
    verified on ``verify`` fresh samples, ``starts`` Sobol points ranked first (None: the
    ``starts`` of :class:`AdaptSettings`)."""

    samples: int = 16
    objective: str = "worst"
    q: float = 0.1
    iterations: int = 10
    verify: int = 64
    starts: int | None = None

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective: expected one of {OBJECTIVES}, got {self.objective!r}")


__all__ = [
    "MEASURED",
    "OBJECTIVES",
    "SENSITIVITY_COST",
    "VARIANTS",
    "AdaptSettings",
    "RobustSettings",
]

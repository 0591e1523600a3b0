"""The ``uncertainty:`` block: how the true system differs from the model (Monte Carlo).

What the keys mean for a sample is :mod:`rfggd_cli.samples`; this is their validation (names of
constants and states are checked against the scenario in :mod:`rfggd_cli.config.models`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

from pydantic import AfterValidator, Field, StrictFloat, StrictInt

from rfggd_cli.config.base import ConfigModel, NonNegFloat, NonNegInt, PositiveInt

if TYPE_CHECKING:
    from rfggd_cli.samples import SampleModel


def _ordered(pair: tuple[float, float]) -> tuple[float, float]:
    lo, hi = pair
    if not lo <= hi:
        raise ValueError(f"expected [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
    return pair


Range = Annotated[tuple[StrictFloat | StrictInt, StrictFloat | StrictInt], AfterValidator(_ordered)]


class UncertaintyConfig(ConfigModel):
    """The true system differs from the model: per Monte Carlo sample, ``mismatch`` constants
    drawn uniformly in [lo, hi], additive Gaussian noise of standard deviation σ on ẋ of the
    ``disturbance`` states at every step, and the initial state drawn uniformly in the ``x0``
    ranges (absolute values); ``samples`` samples, seeded by ``seed``; batched ``chunk_size``
    samples at a time (chunks also run on Dask: with --workers/--scheduler, and on a local
    cluster started by itself for large evaluations unless ``auto_workers`` is false)."""

    mismatch: dict[str, Range] = Field(default_factory=dict)
    disturbance: dict[str, NonNegFloat] = Field(default_factory=dict)
    x0: dict[str, Range] = Field(default_factory=dict)
    samples: PositiveInt = 1000
    seed: NonNegInt = 0
    chunk_size: PositiveInt = 250
    auto_workers: bool = True

    def sample_model(self) -> SampleModel:
        """How the true systems differ from the model, as the closed loop takes it."""
        # samples imports the rollout and the QP layer: only where samples are drawn
        from rfggd_cli.samples import SampleModel

        return SampleModel(dict(self.mismatch), dict(self.disturbance), dict(self.x0))


__all__ = ["Range", "UncertaintyConfig"]

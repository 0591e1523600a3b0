"""The ``sweep:`` block: the grid's axes, its size limit and where its cells are computed.

An axis is ``start``, ``stop``, ``num`` (inclusive, linear or ``scale: log``) or ``values``;
what an axis sets and whether its points validate is :mod:`rfggd_cli.config.axes`. The grid's
cells are the product of the axes, in axis order, the last axis fastest; a grid larger than
``max_cells`` is refused with its size. ``scheduler`` (an existing Dask cluster) or ``workers``
(a local one) say where chunks of ``chunk_size`` cells are computed.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Literal

from pydantic import Field, StrictFloat, field_validator, model_validator

from rfggd_cli.config.base import ConfigModel, PositiveInt


class AxisSpec(ConfigModel):
    """One sweep axis: ``start``, ``stop``, ``num`` (inclusive, linear or log) or ``values``."""

    start: StrictFloat | None = None
    stop: StrictFloat | None = None
    num: PositiveInt | None = None
    scale: Literal["linear", "log"] = "linear"
    values: Annotated[list[StrictFloat], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _check_form(self) -> AxisSpec:
        ranged = [name for name in ("start", "stop", "num") if getattr(self, name) is not None]
        if self.values is not None:
            if ranged:
                given = ", ".join(f"`{name}`" for name in ranged)
                raise ValueError(
                    f"give either `values` or `start`, `stop`, `num`, got both `values` and {given}"
                )
            if self.scale != "linear":
                raise ValueError("`scale` applies to `start`, `stop`, `num`, not to `values`")
            return self
        missing = [f"`{name}`" for name in ("start", "stop", "num") if name not in ranged]
        if missing:
            raise ValueError(
                f"missing {', '.join(missing)} (give `start`, `stop` and `num`, or `values`)"
            )
        assert self.start is not None and self.stop is not None
        if self.scale == "log" and (self.start <= 0 or self.stop <= 0):
            raise ValueError(
                f"scale: log needs start > 0 and stop > 0, got start = "
                f"{self.start:g}, stop = {self.stop:g}"
            )
        if not math.isfinite(self.stop - self.start):
            raise ValueError("the span stop - start is too large to be represented")
        return self

    def size(self) -> int:
        """Number of points on the axis (without computing them)."""
        return len(self.values) if self.values is not None else int(self.num or 0)

    def points(self) -> list[float]:
        """The axis points: ``values``, or ``num`` points from ``start`` to ``stop`` inclusive,
        evenly spaced (``numpy.linspace``) or geometrically spaced (``numpy.geomspace``)."""
        import numpy as np  # reading a config needs no NumPy until a sweep's points

        if self.values is not None:
            return [float(v) for v in self.values]
        spacing = np.geomspace if self.scale == "log" else np.linspace
        with np.errstate(all="ignore"):
            return [float(v) for v in spacing(self.start, self.stop, self.num)]


_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ucx|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):\d{1,5}$"
)


def is_scheduler_address(text: str) -> bool:
    """``tcp://host:8786``-like (scheme optional; tcp, tls, ucx, ws, wss)."""
    return bool(_ADDRESS.match(text))


def scheduler_problem(text: str) -> str | None:
    """What is wrong with a scheduler address (None: nothing)."""
    if is_scheduler_address(text):
        return None
    return f"expected a Dask scheduler address like tcp://host:8786, got {text!r}"


SWEEP_METRICS = ("time_to_infeasibility", "reward_sum", "time_to_unsafety")
SweepMetric = Literal["time_to_infeasibility", "reward_sum", "time_to_unsafety"]


class SweepConfig(ConfigModel):
    """A parameter grid: axes in config order, the last axis varying fastest."""

    axes: Annotated[dict[str, AxisSpec], Field(min_length=1)]
    scheduler: str | None = None
    workers: PositiveInt | None = None
    chunk_size: PositiveInt = 2500
    max_cells: PositiveInt = 1_000_000
    # per-cell metrics drawn as heatmap panels (None: the informative ones, heatmap.png)
    metrics: Annotated[list[SweepMetric], Field(min_length=1)] | None = None

    @field_validator("metrics")
    @classmethod
    def _once_each(cls, value: list[str] | None) -> list[str] | None:
        twice = sorted({m for m in value or () if value is not None and value.count(m) > 1})
        if twice:
            raise ValueError(f"lists {', '.join(twice)} more than once")
        return value

    @field_validator("scheduler")
    @classmethod
    def _check_scheduler(cls, value: str | None) -> str | None:
        problem = None if value is None else scheduler_problem(value)
        if problem is not None:
            raise ValueError(problem)
        return value

    @model_validator(mode="after")
    def _check_grid(self) -> SweepConfig:
        if self.scheduler is not None and self.workers is not None:
            raise ValueError(
                "give `scheduler` (an existing Dask cluster) or `workers` (a local "
                "cluster of that many processes), not both"
            )
        n_cells = self.n_cells()
        if n_cells > self.max_cells:
            shape = " x ".join(str(n) for n in self.grid_shape())
            raise ValueError(
                f"the grid has {n_cells:,} cells ({shape}), more than sweep.max_cells = "
                f"{self.max_cells:,}; raise `sweep.max_cells` (e.g. --set "
                f"sweep.max_cells={n_cells}) to run it"
            )
        return self

    def grid_shape(self) -> tuple[int, ...]:
        """Number of points per axis, in axis order."""
        return tuple(axis.size() for axis in self.axes.values())

    def n_cells(self) -> int:
        """Number of grid cells (product of the axis sizes)."""
        return math.prod(self.grid_shape())


__all__ = ["SWEEP_METRICS", "AxisSpec", "SweepConfig", "is_scheduler_address", "scheduler_problem"]

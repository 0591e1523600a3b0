"""The config of one cell of a sweep: each axis' value substituted, then validated.

What an axis sets is :func:`rfggd_cli.config.axes.resolve_axis`; this module builds whole
configs from it (it parses them, so it sits above :mod:`rfggd_cli.config.loading`).
"""

from __future__ import annotations

from collections.abc import Mapping

from rfggd_cli.config.axes import coerce_points, lookup, resolve_axis
from rfggd_cli.config.loading import parse_config
from rfggd_cli.config.models import ExperimentConfig, config_to_dict


def axis_target(config: ExperimentConfig, axis: str) -> str:
    """Dotted config path an axis name sets (``a`` -> ``controller.params.a``)."""
    path = resolve_axis(axis, config.scenario, config.param_names(), config_to_dict(config))
    return ".".join(str(key) for key in path)


def cell_config(config: ExperimentConfig, values: Mapping[str, float]) -> ExperimentConfig:
    """The config of one grid cell: each axis value (keyed by axis name) substituted, integral
    floats turned into ints for integer fields, and the sweep block removed."""
    data = config_to_dict(config)
    data.pop("sweep", None)
    params = config.param_names()
    for name, value in values.items():
        path = resolve_axis(name, config.scenario, params, data)
        point = coerce_points(name, lookup(data, path), [value])[0]
        lookup(data, path[:-1])[path[-1]] = point
    return parse_config(data)


__all__ = ["axis_target", "cell_config"]

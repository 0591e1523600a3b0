"""rfggd: recursive-feasibility-guided adaptation of CBF-CLF-QP parameters, from Python.

The public API, in the order of a session (``docs/python.md`` shows each):

* configs: :func:`load_config` (a YAML file and ``--set`` overrides), :func:`parse_config` (a
  mapping), :class:`ExperimentConfig`; bad input raises :class:`ConfigError`, one
  ``key.path: message`` line per problem;
* scenarios: :func:`build_scenario` (the numerical closed loop of a config),
  :func:`make_scenario` (from Python keywords), :class:`Scenario`, and for a scenario of your
  own :class:`ScenarioSpec`, :func:`register_scenario`, :func:`rate_bounds`;
* the commands' jobs: :func:`run_experiment` (``rfggd run``), :func:`run_sweep`
  (``rfggd sweep``), :func:`run_compare` (``rfggd compare``), :func:`redraw` (``rfggd plot``);
* the closed loop: :func:`rollout`, :func:`rollout_jacobians` (∂/∂θ), :func:`run_online`,
  and adaptation: :class:`RFGGD`, :class:`AdaptSettings`;
* your own loop: :class:`Controller` (``u, info = ctrl(t, x)``, from a config or a finished
  run), :class:`OnlineAdapter` (online RFGGD, one call per control step), :class:`StepInfo`;
* the QP layer: :func:`solve_qp` (torch, differentiable), :func:`solve_arrays` (NumPy,
  batched), :class:`QPStatus`;
* second-order-cone programs: :class:`NormCone`, :func:`socp_from_rows`, :func:`solve_socp`,
  and their derivatives :func:`socp_jvp`, :func:`socp_vjp`.

Every name is imported from its module on first use, so ``import rfggd_cli`` (which every
``rfggd`` command runs) imports nothing heavy; ``__version__`` is read from the installed
package's metadata on first use too (:func:`version`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rfggd_cli.adapt.rfggd import RFGGD as RFGGD
    from rfggd_cli.adapt.settings import AdaptSettings as AdaptSettings
    from rfggd_cli.closed_loop import rollout as rollout
    from rfggd_cli.compare import run_compare as run_compare
    from rfggd_cli.config import ExperimentConfig as ExperimentConfig
    from rfggd_cli.config import load_config as load_config
    from rfggd_cli.config import parse_config as parse_config
    from rfggd_cli.config.registry import register_scenario as register_scenario
    from rfggd_cli.config.spec import ScenarioSpec as ScenarioSpec
    from rfggd_cli.control.scenario import Scenario as Scenario
    from rfggd_cli.control.scenario import rate_bounds as rate_bounds
    from rfggd_cli.controller import Controller as Controller
    from rfggd_cli.controller import StepInfo as StepInfo
    from rfggd_cli.errors import ConfigError as ConfigError
    from rfggd_cli.errors import RfggdError as RfggdError
    from rfggd_cli.experiment import run_experiment as run_experiment
    from rfggd_cli.online import run_online as run_online
    from rfggd_cli.online_adapter import OnlineAdapter as OnlineAdapter
    from rfggd_cli.plots import redraw as redraw
    from rfggd_cli.qp import QPStatus as QPStatus
    from rfggd_cli.qp import solve_arrays as solve_arrays
    from rfggd_cli.qp import solve_qp as solve_qp
    from rfggd_cli.scenarios import build_scenario as build_scenario
    from rfggd_cli.scenarios import make_scenario as make_scenario
    from rfggd_cli.sensitivity import rollout_jacobians as rollout_jacobians
    from rfggd_cli.socp import NormCone as NormCone
    from rfggd_cli.socp import socp_from_rows as socp_from_rows
    from rfggd_cli.socp import socp_jvp as socp_jvp
    from rfggd_cli.socp import socp_vjp as socp_vjp
    from rfggd_cli.socp import solve_socp as solve_socp
    from rfggd_cli.sweep import run_sweep as run_sweep

_NAMES = {
    "load_config": "rfggd_cli.config",
    "parse_config": "rfggd_cli.config",
    "ExperimentConfig": "rfggd_cli.config",
    "ConfigError": "rfggd_cli.errors",
    "RfggdError": "rfggd_cli.errors",
    "build_scenario": "rfggd_cli.scenarios",
    "make_scenario": "rfggd_cli.scenarios",
    "Scenario": "rfggd_cli.control.scenario",
    "rate_bounds": "rfggd_cli.control.scenario",
    "ScenarioSpec": "rfggd_cli.config.spec",
    "register_scenario": "rfggd_cli.config.registry",
    "run_experiment": "rfggd_cli.experiment",
    "run_sweep": "rfggd_cli.sweep",
    "run_compare": "rfggd_cli.compare",
    "redraw": "rfggd_cli.plots",
    "rollout": "rfggd_cli.closed_loop",
    "rollout_jacobians": "rfggd_cli.sensitivity",
    "run_online": "rfggd_cli.online",
    "RFGGD": "rfggd_cli.adapt.rfggd",
    "AdaptSettings": "rfggd_cli.adapt.settings",
    "Controller": "rfggd_cli.controller",
    "OnlineAdapter": "rfggd_cli.online_adapter",
    "StepInfo": "rfggd_cli.controller",
    "solve_qp": "rfggd_cli.qp",
    "solve_arrays": "rfggd_cli.qp",
    "QPStatus": "rfggd_cli.qp",
    "NormCone": "rfggd_cli.socp",
    "socp_from_rows": "rfggd_cli.socp",
    "solve_socp": "rfggd_cli.socp",
    "socp_jvp": "rfggd_cli.socp",
    "socp_vjp": "rfggd_cli.socp",
}

__all__ = list(_NAMES)
UNKNOWN_VERSION = "0+unknown"  # the version of a checkout imported without being installed


def version() -> str:
    """The installed distribution's version (``rfggd``), else :data:`UNKNOWN_VERSION`."""
    import importlib.metadata

    try:
        return importlib.metadata.version("rfggd")
    except importlib.metadata.PackageNotFoundError:
        return UNKNOWN_VERSION


def __getattr__(name: str) -> Any:
    # lazy for start-up time: the commands import this package before they know what they need
    if name == "__version__":
        globals()[name] = value = version()
        return value
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rfggd_cli' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_NAMES))

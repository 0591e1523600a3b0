r"""``scenario: system``: a control-affine system and its CBF-CLF-QP written as expressions.

The ``system:`` block declares an optional ``name`` (for titles), ``states``, ``inputs``,
``constants`` (name → number) and ``x0``, the dynamics ẋ = f(t, x) + g(t, x) u (``f``: one
expression per state; ``g``: one row per state, one column per input), ``barriers`` (each
``{name, h, rate, class_k}``), ``clfs`` (each ``{name, V, rate, slack_weight}``), an optional
``cost`` (at most quadratic in u; default ‖u‖²) and an optional ``reward`` r(t, x, u) (it may
use the barrier and CLF names). Input bounds are ``controller.input_bounds: {input: [lo, hi]}``,
numbers or expressions in t, x and the constants. A barrier of relative degree r > 1 is a high-
order CBF and takes r rate names (``rate: [p1, p2]``). The parameters θ are the rate names, in
the order they first appear (barriers, then CLFs); their values are set under
``controller.params``.

``signals`` lists run-time signals: inputs to the controller that are neither states nor
constants (a nominal input u_nom, a reference, an obstacle's position), usable in every
expression like a state but never differentiated through (ṡ = 0 in the rows), unless the run
gives them as functions of t only (then they are substituted, and differentiated in time). They
are the last entries of the scenario's state vector, with f = 0 and g = 0 there; the built
scenario's ``info`` names them (``"signals"``, after the ``"plant_states"``), so a caller sets
those entries before each evaluation. In a run of the command line their values come from the
config's top-level ``signals:`` block (``{u_nom: "-k_p*(v - v_ref)"}``, expressions in t, the
plant states and the constants), set at every step by the dynamics
(:class:`~rfggd_cli.control.expression_parts.SignalDynamics`). A safety filter is the cost
``(u - u_nom)**2`` with ``u_nom`` a signal.

Expressions are data: they are parsed against a whitelist (:mod:`rfggd_cli.expressions`);
derivatives come from sympy (:mod:`rfggd_cli.control.symbolic`), compiled once per system to
vectorised NumPy (cached, so that the cells of a sweep share one compiled system and batch).
``rfggd validate`` prints the derived QP rows.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from rfggd_cli.config.models import ExperimentConfig
from rfggd_cli.config.spec import ScenarioWithConstants
from rfggd_cli.control.batch_rows import BatchRows
from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.scenario import Scenario, rate_bounds
from rfggd_cli.errors import ConfigError
from rfggd_cli.scenarios.system_block import SystemConfig, structure_problems

if TYPE_CHECKING:  # sympy (~0.3 s to import): only where a system is checked or compiled
    from rfggd_cli.control.symbolic import CompiledSystem, SystemSource

COMPILED_CACHE = 32  # compiled systems kept per process
SHOWN_CHARACTERS = 2_000  # of one derived row in `rfggd validate`
SLOW_SECONDS = 2.0  # `rfggd validate` says how long the symbolic work took from here on


def _source(
    block: SystemConfig,
    bounds: Mapping[str, tuple[Any, Any]],
    signals: Mapping[str, Any],
    norm_bounds: tuple[tuple[tuple[str, ...], Any], ...] = (),
) -> SystemSource:
    # sympy: where a system is checked
    from rfggd_cli.control.symbolic import BarrierSource, CLFSource, SystemSource

    return SystemSource(
        states=tuple(block.states),
        inputs=tuple(block.inputs),
        constants=tuple((n, float(v)) for n, v in block.constants.items()),
        f=tuple(block.f),
        g=tuple(tuple(row) for row in block.g),
        barriers=tuple(
            BarrierSource(
                b.name,
                b.h,
                b.rates,
                b.class_k,
                f"system.barriers.{i}",
                b.robust.sigma if b.robust else None,
            )
            for i, b in enumerate(block.barriers)
        ),
        clfs=tuple(
            CLFSource(
                c.name,
                c.V,
                c.rate,
                c.slack_weight,
                f"system.clfs.{i}",
                c.robust.sigma if c.robust else None,
            )
            for i, c in enumerate(block.clfs)
        ),
        cost=block.cost,
        reward=block.reward,
        bounds=tuple((name, lo, hi) for name, (lo, hi) in bounds.items()),
        param_order=tuple(block.rate_names()),
        signals=tuple(block.signals),
        signal_values=tuple((n, signals[n]) for n in block.signals if n in signals),
        norm_bounds=norm_bounds,
    )


@lru_cache(maxsize=COMPILED_CACHE)
def _compiled(key: str) -> CompiledSystem:
    from rfggd_cli.control.symbolic import compile_system  # sympy: where a system is checked

    data = json.loads(key)
    block = SystemConfig.model_validate(data["block"])
    bounds = {name: tuple(pair) for name, pair in data["bounds"].items()}
    norms = tuple((tuple(inputs), radius) for inputs, radius in data["norm_bounds"])
    return compile_system(_source(block, bounds, data["signals"], norms))


def compiled_system(config: ExperimentConfig) -> CompiledSystem:
    """The compiled system of a config (cached by everything but x₀); raises ConfigError."""
    from rfggd_cli.control.symbolic import SystemErrors  # sympy: where a system is checked

    block: SystemConfig = config.block
    key = json.dumps(
        {
            "block": block.model_dump(mode="json"),
            "bounds": {n: list(p) for n, p in config.controller.input_bounds.items()},
            "signals": config.signals or {},
            "norm_bounds": [[n.inputs, n.max] for n in config.controller.input_norm_bounds or ()],
        },
        sort_keys=False,  # the compiled parts take the constants in the block's order, as
    )  # ``with_constants`` and ``info["constants"]`` name them
    try:
        return _compiled(key)
    except SystemErrors as exc:
        raise ConfigError(exc.problems) from None


def start_state(system: CompiledSystem, block: SystemConfig, t0: float = 0.0) -> np.ndarray:
    """x₀ (n_x + n_s,): the block's x0, then the signals at (t₀, x0) where they have
    expressions (NaN for the others: the caller sets them)."""
    from rfggd_cli.control.expression_parts import SignalDynamics  # sympy: with a compiled system

    x0 = np.concatenate([np.array(block.x0, dtype=float), np.full(len(block.signals), np.nan)])
    dyn = system.dynamics
    if not isinstance(dyn, SignalDynamics):
        return x0
    with np.errstate(all="ignore"):  # a value that is not finite is said by `problems`
        return np.real(dyn.with_signals(t0, x0[None])[0]).astype(float)


def build(config: ExperimentConfig) -> Scenario:
    """The numerical scenario of a validated ``scenario: system`` config: its state vector is
    the block's states, then its signals (``info["plant_states"]``, ``info["signals"]``)."""
    system = compiled_system(config)
    block: SystemConfig = config.block
    names = system.param_names
    ctrl = CBFCLFQP(
        dynamics=system.dynamics,
        barriers=system.barriers,
        clfs=system.clfs,
        cost_hessian=system.cost_hessian,
        linear_cost=system.linear_cost,
        slack_weights=tuple(c.slack_weight for c in block.clfs),
        bounds=system.bounds,
        norm_bounds=system.norm_bounds,
        robust=system.robust,
        param_names=names,
        compiled=BatchRows(),
    )
    return Scenario(
        name="system",
        controller=ctrl,
        dt=config.dt,
        x0=start_state(system, block),
        theta0=np.array([config.controller.params[n] for n in names], dtype=float),
        bounds=rate_bounds(names, config.dt),
        reward=system.reward,
        info={
            "name": block.name or "system",
            "constants": dict(block.constants),
            "plant_states": tuple(block.states),
            "signals": tuple(block.signals),
            "signals_of_t": system.of_time,
            **({"units": dict(block.units)} if block.units else {}),
            **_scene(block),
        },
    )


def _scene(block: SystemConfig) -> dict[str, Any]:
    """``{"scene": …}`` for a block with a plane (:mod:`rfggd_cli.control.scene`), else {}."""
    if block.plane is None:
        return {}
    from rfggd_cli.control.scene import scene_of  # sympy: with a compiled system

    return {"scene": scene_of(block)}


class SystemSpec(ScenarioWithConstants):
    """The scenario whose structure is its block: parameters, inputs and states come from it."""

    def parameters(self, block: Any) -> dict[str, float | None]:
        return dict.fromkeys(block.rate_names())

    def rates(self, block: Any) -> tuple[str, ...]:
        return tuple(block.rate_names())

    def input_names(self, block: Any) -> tuple[str, ...]:
        return tuple(block.inputs)

    def state_names(self, block: Any) -> tuple[str, ...]:
        return tuple(block.states)

    def signal_names(self, block: Any) -> tuple[str, ...]:
        return tuple(block.signals)

    def constants(self, block: Any) -> dict[str, float]:
        return {name: float(value) for name, value in block.constants.items()}

    def with_constants(self, scenario: Scenario, values: Any) -> Scenario:
        """Every compiled part takes the constants as arguments: replace them by arrays."""
        ctrl = scenario.controller
        names = list(scenario.info["constants"])
        consts = tuple(
            np.asarray(values[n], dtype=float) if n in values else ctrl.dynamics.consts[i]
            for i, n in enumerate(names)
        )
        swap = {"consts": consts}
        ctrl = dataclasses.replace(
            ctrl,
            dynamics=dataclasses.replace(ctrl.dynamics, **swap),
            barriers=tuple(dataclasses.replace(b, **swap) for b in ctrl.barriers),
            clfs=tuple(dataclasses.replace(c, **swap) for c in ctrl.clfs),
        )
        reward = scenario.reward
        if reward is not None:
            reward = dataclasses.replace(reward, **swap)
        return dataclasses.replace(scenario, controller=ctrl, reward=reward)

    def block_problems(self, block: Any) -> list[str]:
        """Names and shapes (:func:`~rfggd_cli.scenarios.system_block.structure_problems`),
        under ``system.``."""
        return [f"system.{p}" for p in structure_problems(block)]

    def problems(self, config: ExperimentConfig) -> list[str]:
        """Every expression parses and derives, and nothing is NaN or inf at x₀ (its names
        and shapes are checked before: :meth:`block_problems`)."""
        try:
            system = compiled_system(config)
        except ConfigError as exc:
            return exc.problems
        from rfggd_cli.control.symbolic import nonfinite_at  # sympy: where a system is checked

        theta = np.array([config.controller.params[n] for n in system.param_names])
        x0 = start_state(system, config.block)
        if np.isnan(x0).any():  # signals left to the caller: x₀ is not known before a call
            return []
        return [
            f"{key}: is not finite (NaN or inf) at x0 = {list(config.block.x0)}, t = 0"
            for key in nonfinite_at(system, 0.0, x0, theta)
        ]

    def describe(self, config: ExperimentConfig) -> list[str]:
        """The derived QP rows, G z ≤ h with z = (u, δ): what the expressions became."""
        system = compiled_system(config)
        block: SystemConfig = config.block
        inputs = ", ".join(block.inputs)
        lines = [f"# derived QP rows (G·u ≤ h, u = ({inputs}); CLF rows also have -δ on the left):"]
        for row in system.rows:
            G, h = _row_text(row)
            lines.append(f"# {row.name} ({row.note}):")
            lines.append(_shown(f"#   {G}"))
            lines.append(_shown(f"#   {h}"))
        lines += _signal_lines(system, config.signals or {})
        if system.seconds >= SLOW_SECONDS:
            lines.append(
                f"# the symbolic work (deriving and compiling) took {system.seconds:.1f} s"
            )
        return lines


def _signal_lines(system: CompiledSystem, given: Mapping[str, Any]) -> list[str]:
    """What ``validate`` says about the run-time signals: each with its expression in a run and
    how the rows treat it."""
    if not system.signals:
        return []
    lines = ["# run-time signals (the last entries of the state vector, set at every step):"]
    for name in system.signals:
        if name not in given:
            lines.append(f"#   {name}: no value (runs need one under signals:; from Python, "
                         "pass it per call)")  # fmt: skip
            continue
        how = ("a function of t: substituted in the rows, differentiated in time"
               if name in system.of_time else "no derivative taken through it")  # fmt: skip
        lines.append(_shown(f"#   {name} = {given[name]}  ({how})"))
    return lines


def row_texts(config: ExperimentConfig) -> dict[str, str]:
    """Row name -> the row as ``validate`` prints it, on one line and uncut:
    ``cbf_h1 (relative degree 1, rate a): G = [...]; h = ...``."""
    rows = compiled_system(config).rows
    return {row.name: f"{row.name} ({row.note}): {'; '.join(_row_text(row))}" for row in rows}


def _row_text(row: Any) -> tuple[str, str]:
    """``G = [...]`` and ``h = ...`` of a derived row, parameters shown by their names."""
    shown = [str(e) for e in _named(row.G)]
    return f"G = [{', '.join(shown)}]", f"h = {_named([row.h])[0]}"


def _shown(line: str) -> str:
    """A row as ``validate`` prints it: cut after SHOWN_CHARACTERS, saying how long it is."""
    if len(line) <= SHOWN_CHARACTERS:
        return line
    return f"{line[:SHOWN_CHARACTERS]} … ({len(line):,} characters in all, cut here)"


def _named(exprs: list[Any]) -> list[Any]:
    """Expressions with parameter dummies shown by their names."""
    import sympy  # sympy: where a system is checked

    out = []
    for e in exprs:
        e = sympy.sympify(e)
        out.append(e.subs({d: sympy.Symbol(d.name) for d in e.atoms(sympy.Dummy)}))
    return out


SCENARIO = SystemSpec(
    name="system",
    description="any control-affine system, barriers (high-order too) and CLFs written as "
    "expressions in the `system:` block",
    block=SystemConfig,
    build=build,
    expression_bounds=True,
    params_help="the rate names of its barriers and CLFs (set under controller.params)",
)

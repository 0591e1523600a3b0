r"""The CBF-CLF-QP controller in your own loop: ``u, info = ctrl(t, x)``.

A :class:`Controller` is the policy u = π_QP(t, x; θ) of a config (:meth:`Controller.from_config`)
or of a finished ``rfggd run`` with its adapted θ (:meth:`Controller.from_run`), evaluated by the
same code the CLI's rollouts use (:func:`rfggd_cli.policy.evaluate_policy`). Calls take plain
1-D arrays (or floats for one state) and the time in seconds::

    ctrl = Controller.from_run("runs/acc-run")
    u, info = ctrl(t, x)          # u (n_u,); info.status, info.margins, info.active, ...
    U, infos = ctrl.batch(t, X)   # X (B, n_x), U (B, n_u)

The decision vector of the QP is z = (u, δ) with one slack δ_j per CLF; ``u`` is its first
n_u entries, ``info.clf_slacks`` the rest. Margins are e = h_G − G z* ≥ 0, one per row
(``row_names``); ``active`` the rows with e = 0 in the solver's active set. For an infeasible
QP, ``info.limiting`` names the rows of the minimum-slack relaxation that must be relaxed and
``info.min_slacks`` by how much (paper §V-B, Case 2; :func:`rfggd_cli.adapt.assess.minimum_slacks`);
a conic controller's norm bounds that must be widened are named there too (``norm_ax_ay``).

Signals (``system.signals`` of an expression system) are the last entries of the scenario's
state vector; a caller passes their values per call (``signals={"u_nom": 0.3}``) and ``x``
holds the plant's states only. Bad input raises :class:`~rfggd_cli.errors.ControllerInputError`
with one line naming what is wrong.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rfggd_cli.adapt.assess import named_slacks, slacks_and_cones
from rfggd_cli.adapt.cone_slacks import step_cones
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.errors import ConfigError, ControllerInputError, suggest
from rfggd_cli.policy import PolicyStep, evaluate_policy
from rfggd_cli.qp.status import QPStatus

if TYPE_CHECKING:
    from rfggd_cli.config import ExperimentConfig


@dataclass(frozen=True)
class StepInfo:
    """What one controller call found (module docstring): ``status`` of the QP, ``margins``
    e_j per row, ``active`` rows, ``clf_slacks`` δ_j per CLF, and for an infeasible QP the
    ``limiting`` rows and their ``min_slacks`` s_j (empty otherwise); ``params`` the θ used."""

    status: QPStatus
    margins: dict[str, float]
    active: tuple[str, ...]
    clf_slacks: dict[str, float]
    limiting: tuple[str, ...]
    min_slacks: dict[str, float]
    params: dict[str, float]

    @property
    def feasible(self) -> bool:
        """Whether the QP had a solution (``status`` is OPTIMAL)."""
        return self.status == QPStatus.OPTIMAL


@dataclass(frozen=True)
class Row:
    """One QP row G z ≤ h at (t, x): its ``name`` (``cbf_<barrier>``, ``clf_<clf>``,
    ``<input>_max`` / ``<input>_min``), ``G`` (n_z,), ``h``, the ``margin`` h − G z* at the
    solution (NaN if the QP has none), and ``text``: the row as ``rfggd validate`` prints it
    (expression systems; None for a scenario written in Python)."""

    name: str
    G: np.ndarray
    h: float
    margin: float
    text: str | None = None


class Controller:
    """π_QP(t, x; θ) of one scenario (module docstring).

    ``scenario``: the numerical scenario (:func:`rfggd_cli.build_scenario`); ``params``: θ by
    name (missing names keep the scenario's θ₀); ``texts``: row name -> printed row. One
    controller per thread: ``ctrl.with_params({})`` is a copy with buffers of its own."""

    def __init__(
        self,
        scenario: Scenario,
        params: Mapping[str, float] | None = None,
        *,
        texts: Mapping[str, str] | None = None,
        backend: str = "fast",
        config: ExperimentConfig | None = None,
    ) -> None:
        self.scenario = scenario
        self.config = config  # the validated config it was built from, if any
        self.backend = backend
        self.texts = dict(texts or {})
        self._P = scenario.controller.P()
        self.theta = self._theta(params, scenario.theta0)
        names = tuple(scenario.info.get("signals", ()))
        self.signal_names: tuple[str, ...] = names
        self._n_plant = scenario.dynamics.n_x - len(names)
        self._fast: Any = None  # the generated one-state step, False where none (built lazily)
        ctrl = scenario.controller
        self._names = (ctrl.row_names, tuple(c.name for c in ctrl.clfs), ctrl.param_names)
        self._n_u = ctrl.n_u

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def from_config(
        cls,
        config: str | Path | ExperimentConfig,
        params: Mapping[str, float] | None = None,
        *,
        overrides: tuple[str, ...] | list[str] = (),
    ) -> Controller:
        """The controller of a config file (with ``--set``-style ``overrides``) or of a
        validated :class:`~rfggd_cli.config.ExperimentConfig`, with θ = ``params`` over the
        config's ``controller.params``."""
        from rfggd_cli.config import ExperimentConfig, load_config
        from rfggd_cli.scenarios import build_scenario

        if not isinstance(config, ExperimentConfig):
            config = load_config(config, list(overrides), check_sweep=False)
        return cls(build_scenario(config), params, texts=_row_texts(config), config=config)

    @classmethod
    def from_run(cls, run_dir: str | Path) -> Controller:
        """The controller of a finished ``rfggd run``: its ``config.yaml`` with the adapted θ
        of its ``metrics.json`` (``params``); ConfigError naming the file if either is
        missing or not a run's."""
        from rfggd_cli.artifacts import read_json_object
        from rfggd_cli.config import load_config

        run_dir = Path(run_dir)
        metrics = read_json_object(run_dir / "metrics.json")
        config_path = run_dir / "config.yaml"
        if metrics is None or not isinstance(metrics.get("params"), dict):
            raise ConfigError(f"{run_dir / 'metrics.json'}: no run's metrics (with its params)")
        if not config_path.is_file():
            raise ConfigError(f"{config_path}: missing; is {run_dir} a run directory?")
        return cls.from_config(load_config(config_path, check_sweep=False), metrics["params"])

    # -- what it is ---------------------------------------------------------------------------

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.scenario.param_names

    @property
    def params(self) -> dict[str, float]:
        """θ by name."""
        return self.scenario.params_dict(self.theta)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the plant's states, the entries of x (signals excluded)."""
        if self.config is not None:
            names = tuple(self.config.spec.state_names(self.config.block))
        else:
            names = tuple(f"x{i}" for i in range(self.scenario.dynamics.n_x))
        return names[: self._n_plant]

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, the entries of u."""
        if self.config is not None:
            return tuple(self.config.spec.input_names(self.config.block))
        return tuple(f"u{j}" for j in range(self.n_u))

    @property
    def row_names(self) -> tuple[str, ...]:
        return self.scenario.controller.row_names

    @property
    def n_u(self) -> int:
        return self.scenario.controller.n_u

    @property
    def dt(self) -> float:
        """The Euler step of the scenario's model (s)."""
        return self.scenario.dt

    @property
    def x0(self) -> np.ndarray:
        """The scenario's start state (the plant's states, n_x)."""
        return np.array(self.scenario.x0[: self._n_plant], dtype=float)

    def with_params(self, params: Mapping[str, float]) -> Controller:
        """The same controller with θ replaced by ``params`` (by name)."""
        out = replace_controller(self)
        out.theta = self._theta(params, self.theta)
        return out

    # -- calls --------------------------------------------------------------------------------

    def __call__(
        self,
        t: float,
        x: Any,
        signals: Mapping[str, float] | None = None,
        params: Mapping[str, float] | None = None,
    ) -> tuple[np.ndarray, StepInfo]:
        """u (n_u,) and :class:`StepInfo` at time ``t`` (s) and state ``x`` (n_x,)."""
        fast = self._fast if self._fast is not None else self._fast_step()
        if fast:  # the same numbers without the batch (rfggd_cli.control.fast_step)
            state = fast.plain_state(x, signals, self._n_plant, self.signal_names)
            if state is None:  # not the plain case: checked (and refused) as below
                state = self._states(x, signals, batch=False)[0]
            theta = self._theta_for(params)
            G, h, z, _, status, active = fast(float(t), state, theta)
            return z[: self._n_u].copy(), self._info_of(status, G, h, z, active, theta)
        X = self._states(x, signals, batch=False)
        theta = self._theta_for(params)
        step = evaluate_policy(self.scenario.controller, float(t), X, theta[None], P=self._P,
                               backend=self.backend)  # fmt: skip
        return step.z[0, : self.n_u].copy(), self._info(step, 0, theta, float(t), X[0])

    def _fast_step(self) -> Any:
        """The generated one-state step of an expression system (False where none applies or
        the backend is not ``fast``), built on the first call."""
        self._fast = False
        if self.backend == "fast":
            from rfggd_cli.control.fast_step import fast_step

            sc = self.scenario
            self._fast = fast_step(sc.controller, sc.t0, sc.x0, self.theta) or False
        return self._fast

    def batch(
        self,
        t: float,
        X: Any,
        thetas: Any = None,
        signals: Mapping[str, Any] | None = None,
    ) -> tuple[np.ndarray, list[StepInfo]]:
        """U (B, n_u) and one StepInfo per row of X (B, n_x), with θ (B, n_θ) or this
        controller's θ for every row (NaN rows of U where a QP has no solution)."""
        states = self._states(X, signals, batch=True)
        B = states.shape[0]
        theta = self.theta if thetas is None else np.asarray(thetas, dtype=float)
        theta = np.broadcast_to(theta, (B, self.theta.size)).copy()
        step = evaluate_policy(self.scenario.controller, float(t), states, theta, P=self._P,
                               backend=self.backend)  # fmt: skip
        infos = [self._info(step, b, theta[b], float(t), states[b]) for b in range(B)]
        return step.z[:, : self.n_u].copy(), infos

    def rows(
        self,
        t: float,
        x: Any,
        signals: Mapping[str, float] | None = None,
        params: Mapping[str, float] | None = None,
    ) -> list[Row]:
        """The QP rows at (t, x), named, with their values and printed text."""
        X = self._states(x, signals, batch=False)
        theta = self._theta_for(params)
        step = evaluate_policy(self.scenario.controller, float(t), X, theta[None], P=self._P,
                               backend=self.backend)  # fmt: skip
        margins = step.h[0] - step.G[0] @ step.z[0]
        return [
            Row(name, step.G[0, j].copy(), float(step.h[0, j]), float(margins[j]),
                self.texts.get(name))
            for j, name in enumerate(self.row_names)
        ]  # fmt: skip

    def model_step(self, t: float, x: Any, u: Any, signals: Mapping[str, float] | None = None):
        """x_{k+1} of the controller's own model from (t, x) under u: the Euler step the CLI's
        rollouts take (the plant's states, n_x)."""
        X = self._states(x, signals, batch=False)
        U = np.asarray(u, dtype=float).reshape(1, self.n_u)
        dyn = self.scenario.dynamics
        nxt = dyn.step(float(t), X, U, self.scenario.dt)
        return nxt[0, : self._n_plant].copy()

    # -- checks and records -------------------------------------------------------------------

    def _theta_for(self, params: Mapping[str, float] | None) -> np.ndarray:
        """θ of one call: this controller's, with ``params`` (by name) over it."""
        return self.theta if params is None else self._theta(params, self.theta)

    def _theta(self, params: Mapping[str, float] | None, base: np.ndarray) -> np.ndarray:
        theta = np.array(base, dtype=float)
        for name, value in (params or {}).items():
            if name not in self.param_names:
                hint = suggest(name, self.param_names)
                raise ControllerInputError(
                    f"params: unknown parameter {name!r}{hint}; this controller has "
                    f"{', '.join(self.param_names)}"
                )
            if not np.isfinite(float(value)):
                raise ControllerInputError(f"params.{name}: expected a finite number, got {value}")
            theta[self.param_names.index(name)] = float(value)
        return theta

    def _states(self, x: Any, signals: Mapping[str, Any] | None, *, batch: bool) -> np.ndarray:
        """The scenario's state rows (B, n_x): the plant's states with the signals after."""
        X = np.asarray(x, dtype=float)
        n = self._n_plant
        want = f"(B, {n})" if batch else f"({n},)"
        if (batch and (X.ndim != 2 or X.shape[1] != n)) or (
            not batch and X.shape not in ((n,), () if n == 1 else (n,))
        ):
            raise ControllerInputError(
                f"x: expected shape {want}, one value per state ({', '.join(self.state_names)})"
                f", got shape {X.shape}"
            )
        X = X.reshape(-1, n)
        if not np.isfinite(X).all():
            raise ControllerInputError(f"x: not finite (NaN or inf): {X.tolist()}")
        given = dict(signals or {})
        unknown = [s for s in given if s not in self.signal_names]
        if unknown:
            known = ", ".join(self.signal_names) or "none"
            raise ControllerInputError(
                f"signals: unknown signal {unknown[0]!r}{suggest(unknown[0], self.signal_names)}"
                f"; this controller's signals: {known}"
            )
        if not self.signal_names:
            return X
        missing = [s for s in self.signal_names if s not in given]
        if missing:
            raise ControllerInputError(f"signals.{missing[0]}: missing; give it at every call")
        cols = [np.broadcast_to(np.asarray(given[s], dtype=float), X.shape[:1])
                for s in self.signal_names]  # fmt: skip
        return np.concatenate([X, np.stack(cols, -1)], axis=1)

    def _info(self, step: PolicyStep, b: int, theta: np.ndarray, t: float,
              x: np.ndarray) -> StepInfo:  # fmt: skip
        return self._info_of(int(step.status[b]), step.G[b], step.h[b], step.z[b],
                             step.active[b], theta, (t, x))  # fmt: skip

    def _info_of(self, code: int, G: np.ndarray, h: np.ndarray, z: np.ndarray,
                 act: np.ndarray, theta: np.ndarray,
                 at: tuple[float, np.ndarray] | None = None) -> StepInfo:  # fmt: skip
        """StepInfo of one QP: its status code, rows G (p, n_z) and h (p,), solution z (n_z,),
        active set (p,) and θ (n_θ,); ``at``: (t, x) of the step (a conic controller's cones
        there enter the minimum-slack problem)."""
        status = _STATUS[code]
        names, slack_names, param_names = self._names
        limiting: tuple[str, ...] = ()
        min_slacks: dict[str, float] = {}
        if status == QPStatus.OPTIMAL:
            e = h - G @ z
            margins = dict(zip(names, e.tolist(), strict=True))
            active = tuple(n for n, a in zip(names, act.tolist(), strict=True) if a)
            slacks = dict(zip(slack_names, z[self._n_u :].tolist(), strict=True))
        else:
            margins = dict.fromkeys(names, float("nan"))
            active, slacks = (), dict.fromkeys(slack_names, float("nan"))
            if status == QPStatus.INFEASIBLE and np.isfinite(G).all():
                ctrl = self.scenario.controller
                cones = step_cones(ctrl, *at) if at is not None else None
                s, _, _, t_I = slacks_and_cones(G, h, self._n_u, cones)
                min_slacks = named_slacks(ctrl, s, t_I)
                limiting = tuple(min_slacks)
        params = dict(zip(param_names, theta.tolist(), strict=True))
        return StepInfo(status, margins, active, slacks, limiting, min_slacks, params)


_STATUS = {int(s): s for s in QPStatus}


def replace_controller(ctrl: Controller) -> Controller:
    """A shallow copy of ``ctrl`` (its scenario, texts and compiled fast step shared; the fast
    step's buffers its own)."""
    out = Controller.__new__(Controller)
    out.__dict__.update(ctrl.__dict__)
    out.theta = ctrl.theta.copy()
    if ctrl._fast:  # the compiled step shared, its buffers not: a copy per thread is safe
        out._fast = ctrl._fast.copy()
    return out


def _row_texts(config: ExperimentConfig) -> dict[str, str]:
    """Row name -> the row as ``rfggd validate`` prints it (expression systems; empty for a
    scenario written in Python)."""
    if config.scenario != "system":
        return {}
    from rfggd_cli.scenarios.system import row_texts

    return row_texts(config)


__all__ = ["Controller", "Row", "StepInfo"]

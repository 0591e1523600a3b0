"""Online RFGGD in real time (``python -m bench online``, part of ``make bench``).

Each row is one online run of a shipped config with ``adaptation.mode=online`` and only the
start θ (and where said, the bounds or the look-ahead settings) changed on the command line:
feasible steps against the constant θ's, the wall time of the online loop (the model's own
closed loop, :func:`rfggd_cli.online.run_online`) and its real-time factor = simulated time /
wall time. The reference, in the same process, is the same look-ahead adapted at every step
(``replan_every: 1``, the behaviour before it existed). The wall time is split into phases:
look-ahead (shifting θ's look-ahead by a step and assessing it), candidate rollouts (the
batched rollouts of trial θs and fresh look-aheads), sensitivities (∂/∂θ over the look-ahead),
the direction LP, and the rest (the true step's QP, bookkeeping).
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rfggd_cli.config import load_config
from rfggd_cli.experiment import run_constant
from rfggd_cli.scenarios import build_scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
BOUNDED = "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}"
EVERY_STEP = "adaptation.replan_every=1"

# (label, config, overrides beyond mode=online, goal: real-time factor)
CASES = [
    ("ACC from alpha = 5", "acc.yaml", ["controller.params.alpha=5"], 2.0),
    ("double integrator from (p1, p2) = (10, 3)", "double_integrator.yaml",
     ["controller.params.p1=10", "controller.params.p2=3"], 2.0),
    ("leader-follower, |v|, |w| <= 4", "leader_follower.yaml",
     [BOUNDED, "adaptation.replan_every=10"], 3.0),
    ("leader-follower (reward)", "leader_follower.yaml",
     ["adaptation.horizon=30", "adaptation.replan_every=10"], 5.0),
]  # fmt: skip

PHASES = (
    ("look-ahead", "rfggd_cli.online", "shift_lookahead"),
    ("look-ahead", "rfggd_cli.online", "assess_rollout"),
    ("candidates", "rfggd_cli.adapt.method", "Problem.evaluate"),
    ("sensitivities", "rfggd_cli.adapt.method", "Problem.differentiate"),
    ("LP", "rfggd_cli.adapt.lp", "DirectionLP.solve"),
)


@contextmanager
def phase_timer():
    """Wrap the functions of :data:`PHASES` to add up their wall time per phase."""
    import importlib

    spent: dict[str, float] = defaultdict(float)
    undo = []
    for phase, module_name, attr in PHASES:
        owner: Any = importlib.import_module(module_name)
        *path, name = attr.split(".")
        for part in path:
            owner = getattr(owner, part)
        original = getattr(owner, name)

        def timed(*args, _f=original, _p=phase, **kwargs):
            t = time.perf_counter()
            try:
                return _f(*args, **kwargs)
            finally:
                spent[_p] += time.perf_counter() - t

        setattr(owner, name, timed)
        undo.append((owner, name, original))
    try:
        yield spent
    finally:
        for owner, name, original in reversed(undo):
            setattr(owner, name, original)


def online_run(config: str, sets: list[str]) -> tuple[Any, int, Any, float, dict[str, float]]:
    """(config, constant θ's feasible steps, the online result, loop wall s, s per phase)."""
    from rfggd_cli.online import run_online

    cfg = load_config(CONFIGS / config, ["adaptation.mode=online", *sets])
    scenario = build_scenario(cfg)
    constant = int(run_constant(cfg, scenario).roll.time_to_infeasibility[0])
    with phase_timer() as spent:
        t = time.perf_counter()
        res = run_online(scenario, cfg.steps, cfg.adaptation.horizon, cfg.adapt_settings())
        wall = time.perf_counter() - t
    return cfg, constant, res, wall, dict(spent)


def phases_text(wall: float, spent: dict[str, float]) -> str:
    names = ["look-ahead", "candidates", "sensitivities", "LP"]
    parts = [f"{n} {spent.get(n, 0.0):.2f}" for n in names]
    return ", ".join([*parts, f"rest {wall - sum(spent.values()):.2f} s"])


def bench_online(rows: list[tuple]) -> None:
    """One row per case of :data:`CASES` (module docstring)."""
    online_run("car_system.yaml", [])  # warm-up: numba's cached kernels load once a process
    for label, config, sets, goal in CASES:
        cfg, constant, res, wall, spent = online_run(config, sets)
        _, _, ref, ref_wall, ref_spent = online_run(config, [*sets, EVERY_STEP])
        simulated = cfg.steps * cfg.dt
        a = cfg.adaptation
        feasible = int(res.roll.time_to_infeasibility[0])
        rows.append((
            f"online {label}, H = {a.horizon}, replan_every {a.replan_every}: {feasible} of "
            f"{cfg.steps} (constant {constant})",
            wall,
            f">= {goal:g}x real time: {simulated / wall:.2f}x",
            f"every step {ref_wall:.2f} s ({ref_wall / wall:.1f}x, "
            f"{int(ref.roll.time_to_infeasibility[0])} of {cfg.steps}); phases "
            f"{phases_text(wall, spent)}; every step: {phases_text(ref_wall, ref_spent)}",
        ))  # fmt: skip


__all__ = ["CASES", "bench_online"]

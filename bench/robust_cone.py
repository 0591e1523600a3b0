"""``python -m bench.robust_cone``: what the robust SOC barrier buys, the README table.

``configs/acc_robust.yaml`` in three versions on the same 1000 sampled true cars (its
``uncertainty:`` block, seed 0): the plain headway barrier (its ``robust`` key removed), the
plain barrier with a constant margin ε (ḣ ≥ −αh + ε; ε = 0.1, ε = 0.535 = σ at the lead car's
speed and u = 0, and ε = 0.786 = max σ(v)·√2, the cone's largest value for v ≤ vd, |u| ≤ 1), and
the robust barrier ḣ + αh ≥ σ(v)‖(1, u)‖₂. Each at the same θ (k = 0, α as the columns say;
α = 0.428 is RFGGD's θ for the robust config from α = k = 5): the fraction of samples that stay
feasible and the fraction that stay safe (the true barrier z − τv ≥ 0 at every step), and the
mean reward over the samples and steps.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np

from rfggd_cli.config.loading import load_yaml, parse_config
from rfggd_cli.samples import draw, rollout_samples
from rfggd_cli.scenarios import build_scenario

ROOT = Path(__file__).resolve().parents[1]
ALPHAS = (0.428, 1.0, 2.0, 5.0)
VARIANTS = (("plain barrier", None), ("margin ε = 0.1", 0.1), ("margin ε = 0.535", 0.535),
            ("margin ε = 0.786", 0.786), ("robust SOC barrier σ(v)‖(1, u)‖", "robust"))  # fmt: skip


def variant(base: dict, how: float | str | None) -> dict:
    """The config's data with the barrier plain (``None``), plain with margin ε (a number) or
    robust (``"robust"``, as shipped)."""
    data = copy.deepcopy(base)
    if how != "robust":
        data["system"]["barriers"][0].pop("robust")
    if isinstance(how, float):
        data["controller"]["margin"] = how
    return data


def table(samples: int | None = None) -> list[str]:
    base = load_yaml((ROOT / "configs" / "acc_robust.yaml").read_text(encoding="utf-8"))
    cells = " | ".join(f"α = {a:g}: feasible / safe" for a in ALPHAS)
    lines = [f"| barrier | {cells} | mean reward, α = 1 |",
             "|---|" + "---|" * (len(ALPHAS) + 1)]  # fmt: skip
    for label, how in VARIANTS:
        cfg = parse_config(variant(base, how))
        sc = build_scenario(cfg)
        u = cfg.uncertainty
        assert u is not None
        K = samples or u.samples
        smp = draw(u.sample_model(), sc, range(K), steps=cfg.steps, seed=u.seed)
        row, reward, start = [], "", time.perf_counter()
        for alpha in ALPHAS:
            r = rollout_samples(sc, sc.theta_from({"alpha": alpha, "k": 0.0}), smp,
                                steps=cfg.steps)  # fmt: skip
            feasible = np.mean(r.time_to_infeasibility >= cfg.steps)
            safe = np.mean(r.time_to_unsafe > cfg.steps)
            row.append(f"{feasible:.3f} / {safe:.3f}")
            if alpha == 1.0:
                reward = f"{np.nanmean(r.rewards):.4f}"
        wall = time.perf_counter() - start
        lines.append(f"| {label} | {' | '.join(row)} | {reward} | <!-- {wall:.0f} s -->")
    return lines


if __name__ == "__main__":
    print("\n".join(table()))

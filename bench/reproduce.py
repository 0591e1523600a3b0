"""``python -m bench.reproduce``: the car reproduction table (README), variants × paper starts.

Runs configs/car.yaml with each ``adaptation.variant`` from the two starts of the paper and prints
a Markdown table of time to infeasibility after each number of iterations.
"""

from __future__ import annotations

from pathlib import Path

from rfggd_cli.config import load_config
from rfggd_cli.experiment import run_experiment

CAR = Path(__file__).resolve().parents[1] / "configs" / "car.yaml"
STARTS = [
    ("(3, 1), x0 = 0.5", ["car.x0=0.5", "controller.params.a=3", "controller.params.b=1"]),
    ("(0.2, 4.5), x0 = 0.1", ["car.x0=0.1", "controller.params.a=0.2", "controller.params.b=4.5"]),
]
VARIANTS = ["paper", "unconstrained", "verified"]


def main() -> None:
    print(
        "| start (a, b) | variant | initial | after 5 | after 10 | after 20 | final (a, b) | "
        "wall s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, sets in STARTS:
        for v in VARIANTS:
            cfg = load_config(CAR, [*sets, f"adaptation.variant={v}", "adaptation.iterations=20"])
            m = run_experiment(cfg).metrics
            per = m["time_to_infeasibility_per_iteration"]
            at = [per[min(k, len(per) - 1)] for k in (5, 10, 20)]
            p = m["params_final"]
            print(
                f"| {label} | {v} | {per[0]} | {at[0]} | {at[1]} | {at[2]} | "
                f"({p['a']:.3g}, {p['b']:.3g}) | {m['wall_seconds']:.2f} |"
            )


if __name__ == "__main__":
    main()

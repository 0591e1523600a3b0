"""The README's reproduction table, pinned: ``python -m bench.reproduce`` prints it.

The car of the paper's Example 2 from both starts, each variant, 20 iterations, through the
same path as the bench (``load_config(configs/car.yaml, overrides)`` and ``run_experiment``).
Times to infeasibility are integers and pinned exactly, per iteration; the final (a, b) as the
README prints them (3 significant digits). The verified runs end with a at its bound 1/Δt = 100;
their b is not unique (every b of an interval gives the 142 steps of the physical limit), and it
is ill-conditioned (a change of 1e-12 in the start moves it by about 1e-9), so it is pinned only
to the README's digits, and checked by what matters: the closed form gives 142 steps at (a, b).
"""

from __future__ import annotations

import re
from typing import Any

import pytest

import bench.reproduce
from rfggd_cli.adapt.trust_region import STOP_ITERATIONS, STOP_NO_ASCENT
from tests.car_recursion import car_time_to_infeasibility
from tests.paths import ROOT

START_A, START_B = "(3, 1), x0 = 0.5", "(0.2, 4.5), x0 = 0.1"
# time to infeasibility of the current iterate after each iteration (0: the start)
PER_ITERATION = {
    (START_A, "verified"): [91, 131, 138, 141, 142, 142, 142],
    (START_B, "verified"): [43, 102, 130, 138, 141, 142, 142, 142],
}
AFTER_5_10_20 = {
    (START_A, "paper"): (131, 136, 139),
    (START_A, "unconstrained"): (129, 135, 139),
    (START_A, "verified"): (142, 142, 142),
    (START_B, "paper"): (124, 134, 138),
    (START_B, "unconstrained"): (124, 133, 138),
    (START_B, "verified"): (142, 142, 142),
}


@pytest.fixture(scope="module")
def reproduction() -> tuple[str, dict[tuple[str, str], dict[str, Any]]]:
    """The bench's printed table, and the metrics of each of its runs by (start, variant)."""
    import contextlib
    import io

    runs: list[dict[str, Any]] = []
    original = bench.reproduce.run_experiment

    def recording(config: Any, **kwargs: Any) -> Any:
        result = original(config, **kwargs)
        runs.append(result.metrics)
        return result

    out = io.StringIO()
    bench.reproduce.run_experiment = recording
    try:
        with contextlib.redirect_stdout(out):
            bench.reproduce.main()
    finally:
        bench.reproduce.run_experiment = original
    keys = [(label, v) for label, _ in bench.reproduce.STARTS for v in bench.reproduce.VARIANTS]
    return out.getvalue(), dict(zip(keys, runs, strict=True))


def table_rows(text: str) -> list[list[str]]:
    """The data rows of the first Markdown table whose header starts with "| start (a, b)"."""
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("| start (a, b) |"))
    rows = []
    for line in lines[first + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def test_readme_table_is_what_the_bench_prints(reproduction) -> None:
    printed, _ = reproduction
    readme = table_rows((ROOT / "README.md").read_text(encoding="utf-8"))
    bench_rows = table_rows(printed)
    assert len(readme) == len(bench_rows) == 6
    for ours, theirs in zip(bench_rows, readme, strict=True):
        assert ours[:-1] == theirs[:-1]  # every column but the wall time
        assert re.fullmatch(r"\d+\.\d\d", ours[-1])


@pytest.mark.parametrize(("start", "variant"), list(AFTER_5_10_20))
def test_time_to_infeasibility_after_5_10_20_iterations(reproduction, start, variant) -> None:
    m = reproduction[1][(start, variant)]
    per = m["time_to_infeasibility_per_iteration"]
    initial = 91 if start == START_A else 43
    assert per[0] == m["initial_time_to_infeasibility"] == initial
    assert tuple(per[min(k, len(per) - 1)] for k in (5, 10, 20)) == AFTER_5_10_20[start, variant]
    assert m["final_time_to_infeasibility"] == AFTER_5_10_20[start, variant][-1]


@pytest.mark.parametrize("start", [START_A, START_B])
def test_verified_reaches_the_limit_in_4_and_5_steps_and_never_loses_one(
    reproduction, start
) -> None:
    m = reproduction[1][(start, "verified")]
    per = m["time_to_infeasibility_per_iteration"]
    assert per == PER_ITERATION[start, "verified"]
    assert per.index(142) == (4 if start == START_A else 5)
    # README: "after 4 accepted steps ... 142 steps, and a fifth lowers the infeasibility of
    # step 142 further" (from (3, 1)); from (0.2, 4.5) one step more
    assert m["accepted_steps"] == (5 if start == START_A else 6)
    assert m["iterations"] == len(per) - 1 and m["stop_reason"] == STOP_NO_ASCENT
    a, b = m["params_final"]["a"], m["params_final"]["b"]
    assert a == pytest.approx(100.0, rel=0, abs=1e-9)  # the bound 1/Δt
    x0 = 0.5 if start == START_A else 0.1
    assert car_time_to_infeasibility(a, b, x0=x0) == 142  # independent closed form
    assert m["info"]["max_feasible_steps"] == 142


@pytest.mark.parametrize("start", [START_A, START_B])
@pytest.mark.parametrize("variant", ["paper", "unconstrained"])
def test_baselines_run_20_unverified_iterations(reproduction, start, variant) -> None:
    m = reproduction[1][(start, variant)]
    assert m["iterations"] == 20 and m["accepted_steps"] == 20
    assert m["stop_reason"] == STOP_ITERATIONS
    assert m["final_time_to_infeasibility"] < 142  # neither reaches the physical limit
    if variant == "paper":  # θ ← θ + β d, |d_a| at the box 100: a grows by β·100 = 1 per step
        a0 = 3.0 if start == START_A else 0.2
        assert m["params_final"]["a"] == pytest.approx(a0 + 20.0, rel=0, abs=1e-9)


def test_the_variants_differ(reproduction) -> None:
    """``adaptation.variant`` reaches the method: each variant takes its own path."""
    runs = reproduction[1]
    for start in (START_A, START_B):
        paths = {v: runs[start, v]["time_to_infeasibility_per_iteration"] for v in
                 ("paper", "unconstrained", "verified")}  # fmt: skip
        assert len({tuple(p) for p in paths.values()}) == 3, paths

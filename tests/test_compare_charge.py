"""What ``rfggd compare --methods`` charges a sensitivity pass: one rollout by default, a fixed
figure, so the same command gives the same table (issue 26, item 18); ``--sensitivity-cost
measured`` charges its measured wall time, a number charges that number; the charge and its
kind are in metrics.json and compare.md."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from typer.testing import CliRunner

from rfggd_cli.cli import app
from tests.paths import CONFIGS


def compare(out: Path, *extra: str, methods: str = "rfggd,rfggd_starts") -> CliRunner:
    args = ["compare", str(CONFIGS / "car.yaml"), "--methods", methods, "--budget", "30",
            "--seeds", "1", "--out", str(out), "-q", *extra]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    return res


def rows(out: Path) -> list[dict[str, str]]:
    with open(out / "compare.csv", newline="") as f:
        return list(csv.DictReader(f))


def without_wall_time(out: Path) -> list[list[str]]:
    """compare.csv, its wall_seconds column left out (the only one measured in time)."""
    with open(out / "compare.csv", newline="") as f:
        table = list(csv.reader(f))
    keep = [i for i, name in enumerate(table[0]) if name != "wall_seconds"]
    assert len(keep) == len(table[0]) - 1
    return [[line[i] for i in keep] for line in table]


def test_the_same_compare_command_twice_gives_the_same_compare_csv(tmp_path):
    """It used to charge a pass its measured wall time: budget_used and budget_to_best of the
    RFGGD rows differed from run to run (and rfggd_starts' rollouts, where the budget binds)."""
    compare(tmp_path / "a")
    compare(tmp_path / "b")
    assert without_wall_time(tmp_path / "a") == without_wall_time(tmp_path / "b")
    assert (tmp_path / "a" / "best_so_far.csv").read_bytes() == (
        tmp_path / "b" / "best_so_far.csv"
    ).read_bytes()
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert metrics["sensitivity_cost"] == 1.0 and metrics["sensitivity_charge"] == "fixed"
    first = (tmp_path / "a" / "compare.md").read_text().splitlines()[0]
    assert first == (
        "Budget 30 rollouts; a sensitivity pass is charged 1.00 rollouts (the fixed default; "
        "--sensitivity-cost measured charges its measured wall time); horizon 150 steps."
    )
    by = {r["method"]: r for r in rows(tmp_path / "a")}
    rfggd = by["rfggd"]  # 6 rollouts and 6 passes at one rollout each
    assert (rfggd["rollouts"], rfggd["sensitivity_passes"], rfggd["budget_used"]) == (
        "6", "6", "12.0",
    )  # fmt: skip
    assert rfggd["time_to_infeasibility"] == "142"


def test_the_measured_charge_is_still_an_option(tmp_path):
    compare(tmp_path / "m", "--sensitivity-cost", "measured", methods="random,rfggd")
    metrics = json.loads((tmp_path / "m" / "metrics.json").read_text())
    cost = metrics["sensitivity_cost"]
    assert metrics["sensitivity_charge"] == "measured" and 0 < cost < 100
    first = (tmp_path / "m" / "compare.md").read_text().splitlines()[0]
    assert first == (
        f"Budget 30 rollouts; a sensitivity pass is charged {cost:.2f} rollouts (its measured "
        "wall time, which varies from run to run); horizon 150 steps."
    )
    for r in rows(tmp_path / "m"):
        used = int(r["rollouts"]) + cost * int(r["sensitivity_passes"])
        assert abs(float(r["budget_used"]) - used) < 1e-9


def test_a_given_charge_is_kept_and_stated(tmp_path):
    compare(tmp_path / "g", "--sensitivity-cost", "0.5", methods="random,rfggd")
    metrics = json.loads((tmp_path / "g" / "metrics.json").read_text())
    assert metrics["sensitivity_cost"] == 0.5 and metrics["sensitivity_charge"] == "given"
    assert (
        "charged 0.50 rollouts (set by --sensitivity-cost)"
        in (tmp_path / "g" / "compare.md").read_text()
    )
    for r in rows(tmp_path / "g"):
        used = int(r["rollouts"]) + 0.5 * int(r["sensitivity_passes"])
        assert float(r["budget_used"]) == used


def test_a_charge_that_is_no_number_of_rollouts_is_refused_before_anything_is_written(tmp_path):
    for value in ("inf", "nan", "-1", "abc", ""):
        out = tmp_path / "bad"
        args = ["compare", str(CONFIGS / "car.yaml"), "--methods", "rfggd", "--out", str(out),
                "--sensitivity-cost", value]  # fmt: skip
        res = CliRunner().invoke(app, args)
        assert res.exit_code == 2, (value, res.output)
        assert res.output.strip() == (
            f"error: --sensitivity-cost: expected a number of rollouts >= 0 or 'measured', "
            f"got {value!r}"
        )
        assert not out.exists()

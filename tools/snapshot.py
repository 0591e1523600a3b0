"""Byte-for-byte evidence for refactors: run a fixed set of commands, then compare two snapshots.

    python tools/snapshot.py run OUT        # run the set into OUT (outside the repository)
    python tools/snapshot.py run OUT --no-reproduce   # the fixed set without make reproduce
    python tools/snapshot.py diff A B       # compare every file of two snapshots

``run`` calls the ``rfggd`` of the virtual environment as a user would (whole processes, the
figure process included) on the shipped configs, and ``make reproduce`` (its ``results/``
directory and the tables its bench modules print are copied into OUT). ``diff`` compares every
file under A with the same file under B, byte for byte, except for what measures time:

* ``metrics.json``: the keys ``wall_seconds`` and ``compute_seconds`` (anywhere in the tree);
* CSV files: the column ``wall_seconds``; ``compare.md`` and printed Markdown tables: the
  ``wall s`` column; printed output: ``wall time`` lines and the ``wall s`` column;
* ``.rfggd-artifacts`` (the manifest of written files) as a set: two processes append to it.

Everything else, every PNG and GIF included, must be identical. Exit status 0 when the snapshots
agree, 1 with one line per difference otherwise.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RFGGD = ROOT / ".venv" / "bin" / "rfggd"
TIMING_KEYS = {"wall_seconds", "compute_seconds"}

# (name, arguments of rfggd): the fixed set of runs beside `make reproduce`
RUNS = [
    ("car_run", ["run", "configs/car.yaml"]),
    ("car_sweep", ["sweep", "configs/car.yaml"]),
    ("leader_follower_h10", ["run", "configs/leader_follower.yaml", "--set",
                             "adaptation.horizon=10"]),
    ("acc_sweep", ["sweep", "configs/acc.yaml"]),
    ("double_integrator_run", ["run", "configs/double_integrator.yaml"]),
    ("acc_uncertain_run", ["run", "configs/acc_uncertain.yaml"]),
    ("car_compare_methods", ["compare", "configs/car.yaml", "--methods", "constant,random,rfggd",
                             "--budget", "30", "--seeds", "2", "--sensitivity-cost", "0.5"]),
    ("car_system_sweep_workers", ["sweep", "configs/car_system.yaml", "--workers", "2"]),
    ("leader_follower_offline_bounded", ["run", "configs/leader_follower.yaml", "--set",
                                         "adaptation.mode=offline", "--set",
                                         "adaptation.starts=8", "--set",
                                         "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}"]),
]  # fmt: skip
PRINTS = [  # (name, arguments): commands whose output is compared
    ("scenarios", ["scenarios", "-q"]),
    *((f"validate_{p.stem}", ["validate", str(p.relative_to(ROOT))])
      for p in sorted((ROOT / "configs").glob("*.yaml"))),
]  # fmt: skip


def _run(cmd: list[str], out: Path, name: str) -> None:
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    (out / f"{name}.stdout").write_text(res.stdout)
    (out / f"{name}.stderr").write_text(res.stderr)
    (out / f"{name}.rc").write_text(f"{res.returncode}\n")
    print(f"{name}: exit {res.returncode}", flush=True)


def run(out: Path, reproduce: bool = True) -> int:
    out = out.resolve()
    if ROOT in out.parents or out == ROOT:
        print("OUT must be outside the repository", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    printed = out / "printed"
    printed.mkdir(exist_ok=True)
    for name, args in PRINTS:
        _run([str(RFGGD), *args], printed, name)
    for name, args in RUNS:
        _run([str(RFGGD), *args, "--out", str(out / "runs" / name), "--overwrite"], printed, name)
    if not reproduce:
        return 0
    _run(["make", "reproduce"], printed, "make_reproduce")
    shutil.copytree(ROOT / "results", out / "results", dirs_exist_ok=True)
    return 0


def _mask_json(node: object) -> object:
    if isinstance(node, dict):
        return {k: ("<time>" if k in TIMING_KEYS else _mask_json(v)) for k, v in node.items()}
    if isinstance(node, list):
        return [_mask_json(v) for v in node]
    return node


def _mask_csv(text: str) -> str:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or "wall_seconds" not in rows[0]:
        return text
    i = rows[0].index("wall_seconds")
    for row in rows[1:]:
        if i < len(row):
            row[i] = "<time>"
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(rows)
    return buffer.getvalue()


def _cells(line: str) -> list[str]:
    """The cells of a Markdown table row (an escaped ``\\|`` is part of a cell)."""
    return re.split(r"(?<!\\)\|", line.strip()[1:-1])


def _mask_text(text: str) -> str:
    """Printed output without what measures time: ``wall time`` lines, output directories
    (they differ between snapshots), the ``wall`` column of Markdown tables and of the
    fixed-width horizons table, and ``<!-- N s -->`` notes."""
    out: list[str] = []
    column: int | None = None  # the wall column of the Markdown table being read
    fixed = False  # inside the fixed-width table whose last column is ``wall s``
    for line in text.splitlines():
        if "wall time" in line or "directory:" in line:
            continue
        line = re.sub(r"<!-- \d+ s -->", "<!-- <time> -->", line)
        if line.startswith("|"):
            cells = _cells(line)
            walls = [i for i, c in enumerate(cells) if "wall" in c]
            if walls:
                column = walls[0]
            elif column is not None and column < len(cells) and not set(line) <= set("|- "):
                cells[column] = " <time> "
                line = "|" + "|".join(cells) + "|"
        else:
            column = None
            if line.rstrip().endswith("wall s"):
                fixed = True
            elif fixed and line.strip():
                line = line.rsplit(None, 1)[0] + " <time>"
            else:
                fixed = False
        out.append(line)
    return "\n".join(out)


def _canonical(path: Path) -> bytes:
    data = path.read_bytes()
    if path.name == "metrics.json" or (path.suffix == ".json" and path.parent.name != "chunks"):
        try:
            return json.dumps(_mask_json(json.loads(data)), indent=1).encode()
        except ValueError:
            return data
    if path.suffix == ".csv":
        return _mask_csv(data.decode()).encode()
    if path.suffix in (".md", ".stdout", ".stderr"):
        return _mask_text(data.decode()).encode()
    if path.name == ".rfggd-artifacts":
        return "\n".join(sorted(set(data.decode().splitlines()))).encode()
    return data


def diff(a: Path, b: Path) -> int:
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    problems = [f"only in {a}: {p}" for p in sorted(files_a - files_b)]
    problems += [f"only in {b}: {p}" for p in sorted(files_b - files_a)]
    same = 0
    for rel in sorted(files_a & files_b):
        if _canonical(a / rel) == _canonical(b / rel):
            same += 1
        else:
            problems.append(f"differs: {rel}")
    kinds: dict[str, int] = {}
    for rel in files_a & files_b:
        kinds[rel.suffix or rel.name] = kinds.get(rel.suffix or rel.name, 0) + 1
    summary = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    print(f"{same} of {len(files_a | files_b)} files identical ({summary})")
    for line in problems:
        print(line)
    return 1 if problems else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--no-reproduce", action="store_true", help="the fixed set only (minutes)")
    d = sub.add_parser("diff")
    d.add_argument("a", type=Path)
    d.add_argument("b", type=Path)
    args = parser.parse_args(argv)
    if args.command == "run":
        return run(args.out, reproduce=not args.no_reproduce)
    return diff(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())

"""Work in chunks: each chunk's CSV rows persisted at once, assembled in chunk order.

Sweeps (grid cells) and Monte Carlo evaluations (samples) split their items into chunks of a
fixed size. A chunk is computed in-process or as a Dask task (:mod:`rfggd_cli.cluster`); as soon
as it completes its rows are written atomically to ``<dir>/chunk-NNNNN.csv``, so a killed job
resumes from the chunks on disk, and the assembled table has the same bytes whatever computed
the chunks (a chunk's rows depend on its items only). ``plan.json`` in the same directory ties
the files to the work (a digest of the config and the chunking), so that a resume never mixes
chunks of different work. On a cluster with more worker threads than chunks to compute, a
sweep's chunk runs as several tasks, one piece of its cells each (:func:`split_tasks`), joined
into the same chunk file: a grid of a few hundred cells in one chunk still uses every worker.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rfggd_cli.artifacts import record_artifact, write_json_atomic, write_text_atomic

PLAN_FILE = "plan.json"
CHUNK_NAME = re.compile(r"^chunk-\d{5,}\.csv$")  # the names chunk_path gives


def split(n: int, size: int) -> list[list[int]]:
    """Items 0 … n−1 in chunks of ``size`` (the last may be shorter)."""
    return [list(range(i, min(n, i + size))) for i in range(0, n, size)]


def chunk_path(directory: Path, i: int) -> Path:
    return Path(directory) / f"chunk-{i:05d}.csv"


def lines(rows: Sequence[Sequence[str]]) -> str:
    """Formatted rows as CSV text (cells are already formatted, contain no commas)."""
    return "".join(",".join(r) + "\n" for r in rows)


def read_chunk(path: Path) -> list[list[str]]:
    return [line.split(",") for line in Path(path).read_text().splitlines()[1:]]


def digest(data: Any) -> str:
    """sha256 of JSON data (keys sorted)."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def read_plan(directory: Path) -> Any:
    """The plan in ``directory`` (None if there is none; ValueError if unreadable)."""
    path = Path(directory) / PLAN_FILE
    if not path.exists():
        return None
    return json.loads(path.read_text())


def write_plan(directory: Path, plan: Any) -> None:
    """Write ``plan`` into the chunk directory (created, and recorded in the manifest of the run
    directory that holds it, so that ``--overwrite`` removes it)."""
    Path(directory).mkdir(parents=True, exist_ok=True)
    record_artifact(Path(directory))
    write_json_atomic(Path(directory) / PLAN_FILE, plan)


def clear_chunks(directory: Path) -> None:
    """Remove the chunk files of ``directory`` (work of another plan, or of a run that is not
    resumed), so that none of them is ever taken for work of the plan written next."""
    for path in Path(directory).glob("chunk-*.csv"):
        if CHUNK_NAME.match(path.name):
            path.unlink()


def resumed_chunks(directory: Path, n_chunks: int) -> dict[int, list[list[str]]]:
    """The chunks already on disk."""
    return {
        i: read_chunk(chunk_path(directory, i))
        for i in range(n_chunks)
        if chunk_path(directory, i).exists()
    }


TASKS_PER_THREAD = 1  # Dask tasks per worker thread a split sweep aims for: each task has a
# fixed cost (leader-follower, 1000 steps: ~0.09 s per batch, then ~2.1 ms per cell), so two
# half tasks on one worker cost more than one whole
MIN_PIECE = 25  # items per task at least: each task rebuilds its config and scenario


def pieces(items: Sequence[int], n: int) -> list[list[int]]:
    """``items`` in at most ``n`` contiguous pieces of nearly equal size (in order, none
    empty, none below MIN_PIECE items unless there is only one)."""
    n = max(1, min(n, len(items) // MIN_PIECE))
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for j in range(n):
        stop = start + size + (j < extra)
        out.append(list(items[start:stop]))
        start = stop
    return out


def split_tasks(
    todo: Sequence[int], split: Callable[[int, int], list[tuple]], threads: int
) -> dict[tuple[int, int], tuple]:
    """The Dask tasks ``(chunk, piece): args`` of the chunks ``todo`` on ``threads`` worker
    threads: each chunk in ``ceil(TASKS_PER_THREAD · threads / len(todo))`` pieces
    (``split(i, n)``: the args of chunk i's tasks, at most n), so that a grid of fewer chunks
    than workers still keeps them all busy."""
    per_chunk = -(-TASKS_PER_THREAD * threads // max(1, len(todo)))
    return {(i, j): args for i in todo for j, args in enumerate(split(i, per_chunk))}


def compute_chunks(
    todo: Sequence[int],
    compute: Callable[[int], list[list[str]]],
    task: Callable[..., list[list[str]]],
    task_args: Callable[[int], tuple],
    finish: Callable[[int, list[list[str]]], None],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    name: str = "rfggd-chunk",
    split: Callable[[int, int], list[tuple]] | None = None,
) -> None:
    """Compute the chunks ``todo``: in-process with ``compute(i)``, or (``scheduler`` or
    ``workers``) as Dask tasks ``task(*task_args(i))``; ``finish(i, rows)`` as each completes.

    ``split(i, n)``, where a chunk's rows are the rows of its items in order (sweep cells):
    on Dask, chunk i runs as the tasks ``task(*args)`` for the args ``split(i, n)`` returns
    (:func:`split_tasks` picks n from the cluster's threads; without ``split``, one task of
    ``task_args(i)``), and its rows are theirs, joined in that order, when the last one
    completes: the same rows, on every worker."""
    if scheduler is None and workers is None:
        for i in todo:
            finish(i, compute(i))
        return
    if not todo:  # a resumed job with every chunk on disk: no cluster to start
        return
    from rfggd_cli.cluster import run_tasks

    if split is None:  # every chunk one task
        split = lambda i, n: [task_args(i)]  # noqa: E731
    parts: dict[int, dict[int, list[list[str]]]] = {}
    expected: Counter[int] = Counter()

    def tasks_for(threads: int) -> dict[tuple[int, int], tuple]:
        tasks = split_tasks(todo, split, threads)
        expected.update(i for i, _ in tasks)
        return tasks

    def piece_done(key: Any, rows: list[list[str]]) -> None:
        i, j = key
        got = parts.setdefault(i, {})
        got[j] = rows
        if len(got) == expected[i]:
            del parts[i]
            finish(i, [row for k in sorted(got) for row in got[k]])

    run_tasks(task, tasks_for, piece_done, scheduler=scheduler, workers=workers, name=name)


def save_chunk(directory: Path | None, i: int, header: str, rows: list[list[str]]) -> None:
    """Persist a finished chunk (no-op without a directory)."""
    if directory is not None:
        write_text_atomic(chunk_path(directory, i), header + lines(rows))


__all__ = [
    "MIN_PIECE",
    "PLAN_FILE",
    "TASKS_PER_THREAD",
    "chunk_path",
    "clear_chunks",
    "compute_chunks",
    "digest",
    "lines",
    "pieces",
    "read_chunk",
    "read_plan",
    "resumed_chunks",
    "save_chunk",
    "split",
    "split_tasks",
    "write_plan",
]

"""Preparing an output directory: what in it is rfggd's, ``--overwrite``, ``--resume``, the lock.

What is rfggd's in a directory is what its manifest (:data:`rfggd_cli.artifacts.MANIFEST`)
records (:func:`rfggd_entries`); in a directory without one that is recognisably a run of rfggd
before the manifest existed (:func:`is_old_run`), the names rfggd wrote then; in any other
directory, nothing. Nothing else is ever removed or written over: ``--overwrite`` removes
exactly rfggd's entries, and a file of the user's that has the name of one rfggd writes is
refused before anything is removed (:func:`prepare_output_dir`).

A command holds its directory (:func:`claim_output_dir`, :class:`Claim`): locked against every
other command (:mod:`rfggd_cli.dirlock`, the lock file recorded in the manifest while it is
held), then prepared; released when the command ends.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from rfggd_cli.artifacts import (
    MANIFEST,
    TMP_PREFIX,
    read_json_object,
    record_artifact,
    recorded,
    unrecord,
)
from rfggd_cli.chunks import CHUNK_NAME, PLAN_FILE
from rfggd_cli.dirlock import DirectoryLock, acquire
from rfggd_cli.errors import ConfigError
from rfggd_cli.rundir import (
    CHUNK_STORES,
    CHUNKS,
    COMPARE,
    INTERRUPTED,
    ITERATIONS,
    LOCK,
    METRICS,
    REPORT,
    RUN_MARKERS,
    WRITTEN_FILES,
    is_own_report,
)

_HORIZON_TRAJECTORY = re.compile(r"^trajectory_H\d+\.csv$")  # rundir.trajectory_at_horizon


# Every file rfggd writes into a prepared run directory is recorded in its manifest, so that
# --overwrite removes exactly rfggd's files (a user's own mydata.csv or notes.png is kept),
# whatever figures a scenario draws. A directory without a manifest is an old run (rfggd 0.1,
# before the manifest) only if it says so itself (is_old_run); there, and only there, these
# names stand in for the manifest.
_LEGACY_ARTIFACTS = (
    "trajectory*.csv",
    ITERATIONS,
    COMPARE,
    "trajectory.png",
    "heatmap.png",
    "iterates.png",
    "tti_vs_iteration.png",
    "leader_follower.png",
    "compare_panels.png",
    "follow.gif",
    "compare_follow.gif",
    # written before the manifest too (the repository's results/ holds them without one)
    "horizons.csv",
    "barriers.png",
    "bounds.png",
    "best_so_far.csv",
    "best_so_far.png",
    "compare.md",
    "robustness.csv",
    "robustness.png",
    "robust_iterations.csv",
    "scene.png",
    "scene.gif",
    "report.html",  # only a page rfggd wrote, with its generator tag (rundir.is_own_report)
)
# the temporary files of rfggd's atomic writes (tempfile.mkstemp: 8 random characters)
_TEMP_FILE = re.compile(rf"^{re.escape(TMP_PREFIX)}(probe-)?[a-z0-9_]{{8}}(-.+)?$")


# -- whose files: the manifest, or an old run's names -------------------------------------------


def is_old_run(path: Path) -> bool:
    """Whether ``path``, a directory without a manifest, is recognisably a run, sweep or compare
    directory of rfggd before the manifest: its ``metrics.json`` is a JSON object that begins
    like rfggd's (``scenario`` and ``wall_seconds``), its ``INTERRUPTED`` marker is rfggd's (a
    reason, then an ISO time), or its ``chunks/plan.json`` is a chunk plan (``config_sha256``).
    A directory of a user's own files that merely share rfggd's names is none of these."""
    if (path / MANIFEST).exists():
        return False
    metrics = read_json_object(path / METRICS)
    if metrics is not None and {"scenario", "wall_seconds"} <= metrics.keys():
        return True
    plan = read_json_object(path / CHUNKS / PLAN_FILE)
    if plan is not None and "config_sha256" in plan:
        return True
    try:
        lines = (path / INTERRUPTED).read_text(encoding="utf-8").splitlines()
        return len(lines) == 2 and datetime.fromisoformat(lines[1]).tzinfo is not None
    except (OSError, UnicodeDecodeError, ValueError):
        return False


def rfggd_entries(path: Path) -> set[str]:
    """The names in ``path`` that rfggd wrote (and ``--overwrite`` may remove): those its
    manifest records, or, in an old run without one (:func:`is_old_run`), the run's marker
    files and the names rfggd 0.1 wrote; in any other directory, none. The manifest itself
    and the lock are never among them."""
    if (path / MANIFEST).is_file():
        names = recorded(path)
    elif is_old_run(path):
        names = {
            entry.name
            for entry in path.iterdir()
            if entry.name in (*RUN_MARKERS, INTERRUPTED)
            or any(entry.match(pattern) for pattern in _LEGACY_ARTIFACTS)
            or entry.name.startswith(TMP_PREFIX)  # rfggd 0.1's temporary files
        }
        if REPORT in names and not is_own_report(path / REPORT):
            names.discard(REPORT)  # a page of the user's of that name: kept (and refused)
    else:
        names = set()
    names |= {entry.name for entry in path.iterdir() if _TEMP_FILE.match(entry.name)}
    return names - {MANIFEST, LOCK}


def _remove_artifacts(path: Path, names: set[str]) -> None:
    """Remove the entries ``names`` of ``path``: files (and links) at once; a directory (a
    chunk store) is emptied of rfggd's chunk files and removed once empty, so a file of the
    user's inside it is kept, with its directory."""
    for name in sorted(names):
        entry = path / name
        if entry.is_symlink() or entry.is_file():
            entry.unlink()
        elif entry.is_dir():
            for inner in entry.iterdir():
                if inner.is_file() and (
                    CHUNK_NAME.match(inner.name)
                    or inner.name == PLAN_FILE
                    or _TEMP_FILE.match(inner.name)
                ):
                    inner.unlink()
            with contextlib.suppress(OSError):  # not empty: the user's files stay
                entry.rmdir()


def _check_names_free(path: Path, ours: set[str]) -> None:
    """ConfigError naming the first entry of ``path`` that rfggd did not write but would write
    over: a file or directory of a name in :data:`WRITTEN_FILES` or :data:`CHUNK_STORES` (or
    ``trajectory_H<h>.csv``), or a name rfggd wrote that is now a directory where rfggd writes
    a file. Checked before any work, so that nothing of the user's is ever replaced."""
    for entry in sorted(path.iterdir()):
        name = entry.name
        file_name = name in WRITTEN_FILES or _HORIZON_TRAJECTORY.match(name)
        if not file_name and name not in CHUNK_STORES:
            continue
        if name not in ours:
            raise ConfigError(
                f"{entry}: not written by rfggd, which writes its {name} here; move it away "
                "or choose another --out"
            )
        if file_name and entry.is_dir() and not entry.is_symlink():
            raise ConfigError(
                f"{entry}: is a directory, where rfggd writes its {name} file; move it away "
                "or choose another --out"
            )


# -- preparing a directory ---------------------------------------------------------------------


def _check_writable(path: Path) -> None:
    """Raise ConfigError unless a file can be created in ``path``."""
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"{path}: cannot write here: permission denied")
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=f"{TMP_PREFIX}probe-")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write here: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def check_path_limits(path: Path, name: str | None = None) -> None:
    """ConfigError (naming ``name``, e.g. ``--out``, or the path) if a component of ``path``
    still to be created is longer than the file system allows (NAME_MAX, in bytes, of the
    nearest existing directory above it) or the whole path is longer than PATH_MAX."""
    label = name or str(path)
    path = Path(os.path.abspath(path))
    existing = Path(path.anchor)
    for part in path.parts[1:]:  # the deepest directory that exists (a stat of a path with a
        try:  # component too long raises ENAMETOOLONG, which Path.exists does not catch)
            os.stat(existing / part)
        except OSError:
            break
        existing = existing / part
    new_parts = path.parts[len(existing.parts) :]
    limit = _pathconf(existing, "PC_NAME_MAX", 255)
    for part in new_parts:
        size = len(os.fsencode(part))
        if size > limit:
            length = f"{len(part)} characters" + (f" ({size} bytes)" if size != len(part) else "")
            raise ConfigError(
                f"{label}: a path component of {length}, the file system allows {limit}"
            )
    total, most = len(os.fsencode(str(path))), _pathconf(existing, "PC_PATH_MAX", 4096)
    if total >= most:
        raise ConfigError(f"{label}: a path of {total} bytes, the file system allows {most - 1}")


def _pathconf(path: Path, key: str, default: int) -> int:
    try:
        value = os.pathconf(path, key)
    except (OSError, ValueError, AttributeError):
        return default
    return value if value > 0 else default


def _make_dir(path: Path, *, overwrite: bool, resume: bool, name: str | None = None) -> Path:
    """The directory ``path`` created if missing (ConfigError: the flags together, a file in
    the way, a name too long for the file system, a directory that cannot be created or
    written)."""
    if overwrite and resume:
        raise ConfigError("--overwrite and --resume exclude each other: give one of them")
    check_path_limits(path, name)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write here: {exc.strerror or exc}") from None
    _check_writable(path)
    return path


def prepare_output_dir(path: str | Path, *, overwrite: bool = False, resume: bool = False) -> Path:
    """Create (or reuse) an output directory and return it (no lock: :func:`claim_output_dir`
    is what a command calls).

    An existing directory that holds a run (any of RUN_MARKERS, or INTERRUPTED) or any
    non-hidden file is refused unless ``overwrite`` (remove rfggd's artifacts, and only those:
    :func:`rfggd_entries`, the files and chunk directories the manifest lists) or ``resume``
    (keep everything: the job checks that the directory holds its own work,
    :func:`rfggd_cli.rundir.held_work`, before it writes, and
    :func:`rfggd_cli.rundir.finish_directory` drops the ``INTERRUPTED`` marker once the
    resumed work is done, so a refused resume changes nothing). Either way, a file or
    directory rfggd did not write that has the name of one rfggd writes is refused (ConfigError
    naming it), so nothing of the user's is replaced. The prepared directory holds the (hidden)
    manifest, to which every file rfggd writes there is added. Raises ConfigError if the path
    is a file, cannot be created or is not writable.
    """
    path = _make_dir(Path(path), overwrite=overwrite, resume=resume)
    _prepare(path, overwrite=overwrite, resume=resume)
    return path


def _prepare(path: Path, *, overwrite: bool, resume: bool) -> None:
    """:func:`prepare_output_dir` in the existing, writable directory ``path``."""
    entries = [entry for entry in path.iterdir() if not entry.name.startswith(".")]
    ours = rfggd_entries(path)
    if resume:  # the job checks that it is its own work; INTERRUPTED stays until it is done
        _check_names_free(path, ours)
        _adopt(path, ours)
    elif overwrite:
        _check_names_free(path, ours)  # before anything is removed
        _remove_artifacts(path, ours)
        (path / MANIFEST).write_text("", encoding="utf-8")
    elif any(entry.name in (*RUN_MARKERS, INTERRUPTED) for entry in entries):
        raise ConfigError(
            f"{path}: already holds a run; pass --overwrite to replace it or "
            "--resume to continue it"
        )
    elif entries:
        raise ConfigError(
            f"{path}: is not empty; pass --overwrite to write the run into it "
            "(files rfggd did not write are kept)"
        )
    (path / MANIFEST).touch()


def _adopt(path: Path, ours: set[str]) -> None:
    """The manifest of a resumed old run (one without a manifest): the names it wrote."""
    if not (path / MANIFEST).is_file() and ours:
        text = "".join(f"{name}\n" for name in sorted(ours) if not _TEMP_FILE.match(name))
        (path / MANIFEST).write_text(text, encoding="utf-8")


# -- a command's directory: locked, then prepared ------------------------------------------------


State = dict[str, tuple[int, int, int]]  # entry -> (inode, size, mtime in ns)


def _state(path: Path) -> State:
    """What ``path`` holds: every entry, and every entry of its subdirectories (the chunk
    stores), by inode, size and modification time; the lock file aside. Every artifact is
    written by a rename, so a write changes an inode even where it leaves size and time."""
    state: State = {}
    with contextlib.suppress(OSError):
        for entry in os.scandir(path):
            if entry.name == LOCK:
                continue
            info = entry.stat(follow_symlinks=False)
            state[entry.name] = (info.st_ino, info.st_size, info.st_mtime_ns)
            if entry.is_dir(follow_symlinks=False):
                with contextlib.suppress(OSError):
                    for inner in os.scandir(entry.path):
                        info = inner.stat(follow_symlinks=False)
                        key = f"{entry.name}/{inner.name}"
                        state[key] = (info.st_ino, info.st_size, info.st_mtime_ns)
    return state


@dataclass
class Claim:
    """A directory a command holds: ``path``, locked by ``lock`` (None where nothing can be
    locked) until :meth:`release`; ``state``: what it held when the command was ready to start
    its work, so that a failure can tell whether the command changed it (:meth:`changed`)."""

    path: Path
    lock: DirectoryLock | None
    state: State = field(default_factory=dict)

    @property
    def note(self) -> str | None:
        """One line about a stale lock this command took over, else None."""
        return None if self.lock is None else self.lock.note

    def changed(self, name: str | None = None) -> bool:
        """Whether the directory (or its entry ``name``) differs from :attr:`state`: a
        command that failed before it wrote anything leaves it as it was, and unmarked."""
        now = _state(self.path)
        if name is not None:
            return now.get(name) != self.state.get(name)
        return now != self.state

    def release(self) -> None:
        """Unlock the directory and remove its lock file (and the manifest's line of it)."""
        if self.lock is not None and self.lock.held:
            unrecord(self.path, LOCK)
            self.lock.release()


def claim_output_dir(
    path: str | Path, *, overwrite: bool = False, resume: bool = False, name: str | None = None
) -> Claim:
    """Lock the output directory ``path`` (created if missing) for this command, then prepare
    it (:func:`prepare_output_dir`); ConfigError if another command holds it, naming the
    holder (:mod:`rfggd_cli.dirlock`), or if it cannot be prepared (the lock is released).
    ``name``: what messages call the path (``--out``) where it is too long for the disk."""
    path = _make_dir(Path(path), overwrite=overwrite, resume=resume, name=name)
    claim = Claim(path, acquire(path / LOCK))
    try:
        _prepare(path, overwrite=overwrite, resume=resume)
        record_artifact(path / LOCK)  # an artifact while it is held
    except BaseException:
        claim.release()
        raise
    claim.state = _state(path)
    return claim


def claim_directory(path: Path) -> Claim:
    """Lock the existing directory ``path`` as it is (``rfggd plot`` redraws its figures)."""
    claim = Claim(path, acquire(path / LOCK))
    record_artifact(path / LOCK)
    claim.state = _state(path)
    return claim


__all__ = [
    "Claim",
    "check_path_limits",
    "claim_directory",
    "claim_output_dir",
    "is_old_run",
    "prepare_output_dir",
    "rfggd_entries",
]

"""The run manifest: which files of a run directory belong to which run, and who may write it.

Every walk is a *run* with an id (uuid4 hex). ``summary.json`` holds its manifest under the
key ``"run"`` (:data:`SCHEMA`): the id, the UTC creation time, the library version and
``files``, name → sha256 of every file of the run as written (``summary.json`` itself
excepted). The files derived from a run (``joints.npz`` by ``ik``, ``sim.npz`` and
``sim_summary.json`` by ``simulate``) also store the id they were derived from (``run_id``)
and are added to the manifest when written (:func:`add_files`). A reader of several files
checks them with :func:`check_files`: the run id and the hash of every file it reads.

Every file the library writes into a run directory is in :data:`LIBRARY_FILES`, by stage
(walk, ik, simulate): before a stage writes, :func:`set_aside` moves the files of that stage
and the later ones into ``DIR/.previous/`` (files the library does not write stay where
they are). :func:`run_lock` is the lock file ``DIR/.lock`` of a writer.
"""

from __future__ import annotations

import hashlib
import os
import re
import time
import uuid
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..exceptions import RunFileError

try:  # an advisory lock beside the pid (POSIX): a killed holder releases it at once
    import fcntl
except ImportError:  # pragma: no cover - Windows: the pid alone decides
    fcntl = None

#: Key of the manifest in ``summary.json``.
RUN_KEY = "run"

#: Keys of the manifest → meaning.
SCHEMA: dict[str, str] = {
    "id": "run id, 32 lowercase hex digits (uuid4)",
    "created": "UTC creation time of the run, ISO 8601",
    "version": "centauro_gait version that walked it",
    "files": "file name → sha256 (hex) of every file of the run as written, summary.json aside",
}

#: Files written by ``walk`` (``summary.json`` holds the manifest), ``ik`` and ``simulate``.
WALK_FILES = ("trajectory.npz", "summary.json", "plane.png", "velocity.png")
IK_FILES = ("joints.npz", "joints.csv", "walk.gif", "snapshots.png")
SIM_FILES = ("sim.npz", "sim_summary.json", "sim_com_zmp.png", "sim.gif")
#: Every file the library writes into a run directory (the one list of them).
LIBRARY_FILES = WALK_FILES + IK_FILES + SIM_FILES
#: The files of a stage and of the stages derived from it.
STAGE_FILES: dict[str, tuple[str, ...]] = {
    "walk": LIBRARY_FILES,
    "ik": IK_FILES + SIM_FILES,
    "simulate": SIM_FILES,
}

#: Lock file of a writer, and the directory the previous run's files are moved into.
LOCK_NAME = ".lock"
PREVIOUS_DIR = ".previous"

_HEX32 = re.compile(r"[0-9a-f]{32}")
_HEX64 = re.compile(r"[0-9a-f]{64}")
_CHUNK = 1 << 20


@dataclass(frozen=True)
class RunManifest:
    """The ``"run"`` entry of ``summary.json``; the fields are the keys of :data:`SCHEMA`.

    Attributes:
        id: Run id (uuid4 hex, 32 digits).
        created: UTC creation time, ISO 8601.
        version: Library version of the walk.
        files: File name → sha256 hex digest of the file as written.
    """

    id: str
    created: str
    version: str
    files: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"id": self.id, "created": self.created, "version": self.version,
                "files": dict(sorted(self.files.items()))}  # fmt: skip

    @classmethod
    def from_dict(cls, data, path: Path | str = "summary.json") -> RunManifest:
        """The manifest of ``data``; RunFileError naming ``path`` if it is not one."""
        if not isinstance(data, dict):
            raise RunFileError(path, f"{RUN_KEY!r} must be an object {sorted(SCHEMA)}")
        missing = [k for k in SCHEMA if k not in data]
        if missing:
            raise RunFileError(path, f"{RUN_KEY!r} lacks {missing}")
        if not isinstance(data["id"], str) or not _HEX32.fullmatch(data["id"]):
            raise RunFileError(path, f"run id must be 32 hex digits, got {data['id']!r}")
        files = data["files"]
        if not isinstance(files, dict) or not all(
            isinstance(k, str) and isinstance(v, str) and _HEX64.fullmatch(v)
            for k, v in files.items()
        ):
            raise RunFileError(path, "run 'files' must map file names to sha256 hex digests")
        return cls(str(data["id"]), str(data["created"]), str(data["version"]), dict(files))


def new_run(files: dict[str, str] | None = None) -> RunManifest:
    """A new run: fresh uuid4 id, the current UTC time and the library version."""
    from .. import __version__  # at call time: the package is initialised

    created = datetime.now(timezone.utc).isoformat(timespec="seconds")
    return RunManifest(uuid.uuid4().hex, created, __version__, dict(files or {}))


def sha256_file(path: Path | str) -> str:
    """sha256 hex digest of the bytes of ``path``."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def hash_files(run_dir: Path | str, names: Iterable[str]) -> dict[str, str]:
    """name → sha256 of each of ``names`` present in ``run_dir``."""
    run_dir = Path(run_dir)
    return {n: sha256_file(run_dir / n) for n in names if (run_dir / n).is_file()}


def read_manifest(run_dir: Path | str) -> RunManifest:
    """The manifest of ``run_dir/summary.json``.

    Raises:
        RunFileError: the summary is missing or bad, or has no (valid) manifest.
    """
    from .summary import read_summary, summary_path  # summary imports this module

    summ = read_summary(run_dir)
    path = summary_path(run_dir)
    if summ.run is None:
        raise RunFileError(
            path,
            f"no run manifest ({RUN_KEY!r}): not written by 'centauro-gait walk' of this "
            "version; walk again",
        )
    return RunManifest.from_dict(summ.run, path)


def add_files(run_dir: Path | str, run_id: str, names: Iterable[str]) -> RunManifest:
    """Hash ``names`` (files present in ``run_dir``) into the manifest of run ``run_id``.

    Raises:
        RunFileError: ``summary.json`` is now another run (the files were derived from a
            run that has since been replaced).
    """
    return _update(run_dir, run_id, add=names)


def drop_files(run_dir: Path | str, run_id: str, names: Iterable[str]) -> RunManifest:
    """Remove ``names`` from the manifest of run ``run_id`` (they no longer belong to it)."""
    return _update(run_dir, run_id, drop=names)


def _update(run_dir, run_id: str, add: Iterable[str] = (), drop: Iterable[str] = ()):
    from dataclasses import replace

    from .summary import read_summary, summary_path, write_summary

    man = read_manifest(run_dir)
    if man.id != run_id:
        raise RunFileError(
            summary_path(run_dir),
            f"is now run {man.id}, not run {run_id} the files were derived from",
        )
    files = {k: v for k, v in man.files.items() if k not in set(drop)}
    files.update(hash_files(run_dir, add))
    new = RunManifest(man.id, man.created, man.version, files)
    write_summary(run_dir, replace(read_summary(run_dir), run=new.to_dict()))
    return new


def check_files(
    run_dir: Path | str,
    names: Iterable[str],
    derived: dict[str, str] | None = None,
) -> RunManifest:
    """The run of ``run_dir`` after checking that the files ``names`` belong to it.

    Args:
        run_dir: The run directory.
        names: Files about to be read: each must be in the manifest with the same sha256.
        derived: File name → the ``run_id`` it stores (derived files): must be the run's id.

    Raises:
        RunFileError: naming the first file that is of another run, stale or changed.
    """
    run_dir = Path(run_dir)
    man = read_manifest(run_dir)
    for name, rid in (derived or {}).items():
        if rid != man.id:
            got = f"run {rid}" if rid else "no run"
            raise RunFileError(
                run_dir / name,
                f"derived from {got}, but summary.json is run {man.id}: a stale file of "
                "another run; write it again from this run",
            )
    for name in names:
        path = run_dir / name
        if name not in man.files:
            raise RunFileError(
                path, f"not in the manifest of run {man.id} (summary.json): not of this run"
            )
        if not path.is_file():
            raise RunFileError(path, f"file not found (listed in the manifest of run {man.id})")
        if sha256_file(path) != man.files[name]:
            raise RunFileError(
                path,
                f"sha256 differs from the manifest of run {man.id} (summary.json): a file of "
                "another run or changed since it was written",
            )
    return man


def set_aside(run_dir: Path | str, stage: str) -> list[str]:
    """Move the library's files of ``stage`` and the later stages (:data:`STAGE_FILES`) out of
    ``run_dir`` into ``run_dir/.previous/`` (replacing the ones set aside earlier), with the
    temporary files of interrupted writes; return the names moved. Other files stay."""
    run_dir = Path(run_dir)
    names = STAGE_FILES[stage]
    present = [n for n in names if (run_dir / n).is_file()]
    for p in run_dir.glob(".*.tmp"):
        if _tmp_of(p, names):
            p.unlink(missing_ok=True)
    if not present:
        return []
    prev = run_dir / PREVIOUS_DIR
    if prev.exists() and not prev.is_dir():
        raise RunFileError(prev, "must be a directory (the previous run's files go there)")
    try:
        prev.mkdir(exist_ok=True)
        for n in names:  # the previous set aside is of an older run: drop its stage's files
            (prev / n).unlink(missing_ok=True)
        for n in present:
            os.replace(run_dir / n, prev / n)
    except OSError as exc:
        raise RunFileError(prev, f"cannot move the previous run's files: {exc}") from None
    return present


def _tmp_of(path: Path, names: tuple[str, ...]) -> bool:
    """True for an atomic write's temporary ``.NAME.xxxx.tmp`` of one of ``names``."""
    return any(path.name.startswith(f".{n}.") for n in names)


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


@contextmanager
def run_lock(run_dir: Path | str) -> Iterator[Path]:
    """Hold ``run_dir/.lock`` (created with O_CREAT | O_EXCL, holding this pid) while writing.

    A lock whose pid is dead is taken over; a live one refuses.

    Raises:
        RunFileError: another process (its pid named) holds the lock.
    """
    path = Path(run_dir) / LOCK_NAME
    fd = _acquire(path)
    try:
        yield path
    finally:
        try:
            if _same_file(fd, path):
                path.unlink()
        finally:
            os.close(fd)


def _acquire(path: Path, tries: int = 5) -> int:
    for i in range(tries):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
        except FileExistsError:
            fd = _take_over(path, last=i == tries - 1)
            if fd is None:  # gone meanwhile, or its writer is creating it: look again
                time.sleep(0.1)
                continue
            return fd
        except OSError as exc:
            raise RunFileError(path, f"cannot create the lock file: {exc.strerror}") from None
        try:
            if fcntl is not None:  # blocks only while a prober looks at the empty file
                fcntl.flock(fd, fcntl.LOCK_EX)
            os.write(fd, f"{os.getpid()}\n".encode())
        except BaseException:  # e.g. SIGINT: leave no empty lock behind
            path.unlink(missing_ok=True)
            os.close(fd)
            raise
        return fd
    raise RunFileError(path, "cannot take the lock (it keeps changing); try again")


def _take_over(path: Path, last: bool) -> int | None:
    """The fd of the stale lock ``path`` now held by this process; None if it vanished or is
    still empty (its writer is creating it; taken over when ``last``); RunFileError if a live
    writer holds it."""
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        return None
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise _busy(path, _read_pid(fd)) from None
        pid = _read_pid(fd)
        if pid is not None and _alive(pid):
            raise _busy(path, pid)
        if (pid is None and not last) or not _same_file(fd, path):
            os.close(fd)
            return None
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, f"{os.getpid()}\n".encode())
        return fd
    except BaseException:
        if _fd_open(fd):
            os.close(fd)
        raise


def _busy(path: Path, pid: int | None) -> RunFileError:
    who = f"pid {pid}" if pid is not None else "another process"
    return RunFileError(
        path,
        f"held by {who}: another centauro-gait is writing this directory; wait for it, use "
        f"another --out, or remove {path.name} if no such process runs",
    )


def _read_pid(fd: int) -> int | None:
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 64).decode("ascii", "replace").strip()
    return int(text) if text.isdigit() else None


def _same_file(fd: int, path: Path) -> bool:
    try:
        return os.fstat(fd).st_ino == os.stat(path).st_ino
    except FileNotFoundError:
        return False


def _fd_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True

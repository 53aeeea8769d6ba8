"""Atomic writes and checked reads of run files, shared by the format modules.

A format module (:mod:`~centauro_gait.runs.trajectory`, :mod:`~centauro_gait.runs.joints`,
:mod:`~centauro_gait.runs.summary`) declares its schema as a mapping key → :class:`Field`
and calls :func:`write_npz` / :func:`read_npz` (or :func:`write_text` / :func:`read_text`).
Every file carries an integer ``format_version``; a reader refuses a file without it or of
another version. Every refusal is a :class:`~centauro_gait.exceptions.RunFileError`
naming the file.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

import numpy as np

from ..exceptions import RunFileError

#: Name of the version key in every run file.
VERSION_KEY = "format_version"


@dataclass(frozen=True)
class Field:
    """One array of a run file.

    Attributes:
        shape: Dimensions: an int is a fixed size, a str a size shared by the keys of the file
            (e.g. ``"K"`` knots); ``()`` a scalar.
        unit: SI unit (``"m"``, ``"m/s"``, ``"s"``, ``"-"`` for flags and names).
        meaning: What the array holds.
        kind: ``"float"``, ``"bool"``, ``"int"`` or ``"str"``.
        required: False for a key that is absent when its value is not known (the meaning
            says when).
    """

    shape: tuple[int | str, ...]
    unit: str
    meaning: str
    kind: Literal["float", "bool", "int", "str"] = "float"
    required: bool = True


def atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Call ``write`` on a temporary file of ``path``'s directory, then rename it to ``path``.

    A reader sees either the previous file or the complete new one, never half a file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def read_text(path: Path, hint: str = "") -> str:
    """Text of ``path``; RunFileError if it is missing or unreadable."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(path, f"file not found{hint}")
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RunFileError(path, f"cannot read the file: {exc}") from exc


def write_npz(
    path: Path,
    arrays: Mapping[str, np.ndarray],
    version: int,
    compressed: bool = False,
) -> Path:
    """Write ``arrays`` and ``format_version = version`` to the .npz ``path`` atomically."""
    data = {k: np.asarray(v) for k, v in arrays.items()}
    data[VERSION_KEY] = np.array(version, dtype=np.int64)
    save = np.savez_compressed if compressed else np.savez
    return atomic_write(path, lambda f: save(f, **data))


def read_npz(
    path: Path,
    schema: Mapping[str, Field],
    version: int,
    hint: str = "",
) -> dict[str, np.ndarray]:
    """Arrays of the .npz ``path`` checked against ``schema`` and ``version``.

    Returns the schema's keys present in the file (optional keys may be absent); keys not in
    the schema are ignored. Raises RunFileError for a missing, truncated or foreign file, a
    missing or other ``format_version``, a missing required key or a wrong shape.
    """
    path = Path(path)
    if not path.is_file():
        raise RunFileError(path, f"file not found{hint}")
    arrays = _load_all(path)
    _check_version(path, arrays, version)
    missing = [k for k, f in schema.items() if f.required and k not in arrays]
    if missing:
        raise RunFileError(path, f"missing key(s) {missing}")
    out = {k: arrays[k] for k in schema if k in arrays}
    check_shapes(path, out, schema)
    return out


def check_shapes(path, arrays: Mapping[str, np.ndarray], schema: Mapping[str, Field]) -> None:
    """RunFileError unless every array has its schema's shape (named sizes agree) and kind."""
    sizes: dict[str, int] = {}
    for key, f in schema.items():
        if key not in arrays:
            continue
        arr = np.asarray(arrays[key])
        ok = arr.ndim == len(f.shape)
        for dim, n in zip(f.shape, arr.shape if ok else (), strict=False):
            want = sizes.setdefault(dim, n) if isinstance(dim, str) else dim
            ok = ok and n == want
        if not ok:
            want = tuple(sizes.get(d, d) if isinstance(d, str) else d for d in f.shape)
            raise RunFileError(path, f"{key!r} must have shape {f.shape} = {want}, got {arr.shape}")
        if not _kind_ok(arr, f.kind):
            raise RunFileError(path, f"{key!r} must hold {f.kind} values, got dtype {arr.dtype}")


def _kind_ok(arr: np.ndarray, kind: str) -> bool:
    if kind == "str":
        return arr.dtype.kind == "U"
    if kind == "bool":
        return arr.dtype.kind in "bi" or arr.size == 0
    if kind == "int":
        return arr.dtype.kind in "iu"
    return arr.dtype.kind in "fiub"


def _load_all(path: Path) -> dict[str, np.ndarray]:
    errors = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)
    try:
        with open(path, "rb") as f:
            magic = f.read(6)
    except OSError as exc:
        raise RunFileError(path, f"cannot read the file: {exc}") from exc
    if magic == b"\x93NUMPY":
        raise RunFileError(path, "not an .npz archive (a single .npy array)")
    if not magic.startswith(b"PK"):
        raise RunFileError(path, "not an .npz archive (no zip header)")
    try:
        data = np.load(path, allow_pickle=False)
    except errors as exc:
        raise RunFileError(path, f"truncated or corrupt .npz archive: {exc}") from exc
    try:
        with data:
            return {k: data[k] for k in data.files}
    except errors as exc:
        raise RunFileError(path, f"truncated or corrupt .npz archive: {exc}") from exc


def _check_version(path: Path, arrays: Mapping[str, np.ndarray], version: int) -> None:
    if VERSION_KEY not in arrays:
        raise RunFileError(
            path, f"no {VERSION_KEY!r}: written by an older version; write it again (v{version})"
        )
    got = np.asarray(arrays[VERSION_KEY])
    if got.shape != () or got.dtype.kind not in "iu" or int(got) != version:
        raise RunFileError(path, f"{VERSION_KEY} {got.tolist()!r}, this version reads {version}")

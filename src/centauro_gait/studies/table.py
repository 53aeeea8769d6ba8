"""The study table ``DIR/study.parquet``: one row per walk, written with pyarrow.

Columns (:data:`SCHEMA`; ``params.NAME`` columns are added for the ``params.*`` factors of the
study and ``label.NAME`` for its bundles (:mod:`.factors`), typed by pyarrow from their values;
``metrics``, the JSON of the study's extra figures (:mod:`.metrics`), when it names some):

- inputs: ``key`` (hash of the walk's inputs, :func:`.tasks.input_key`), ``index`` (case),
  ``kind``, ``planner``, ``scenario`` (JSON of the walk in the scenario-file layout),
  ``duration`` (s), ``v_x``, ``v_y`` (last segment's velocity, m/s), the study's push
  ``push_start``, ``push_duration`` (s), ``push_fx``, ``push_fy``, ``push_magnitude`` (N),
  ``push_angle`` (deg), and for push studies ``search``, ``search_key``, ``round``, ``probe``;
- figures (:mod:`.tasks`): ``exit_class``, ``reason``, ``survived``, ``fall_time`` (s),
  ``t_end`` (s, last knot walked), ``knots``, ``tracking_error`` (m/s, worst segment),
  ``tracking_rel_error``, ``min_zmp_margin_square_hull``, ``min_zmp_margin_point_polygon`` (m),
  ``mpc_time_median_ms``, ``mpc_time_max_ms``, ``recovered_knots``, ``clipped_segments``;
- the run: ``wall_s`` (s), ``started`` (Unix time, s), ``worker`` (host:pid);
- ``physics`` and ``physics_push`` studies only: the figures of the simulation
  (:data:`PHYSICS_SCHEMA`, described in :data:`.physics.PHYSICS_FIGURES`);
- ``physics_push`` studies with named instants: ``gait_instant`` (the name of a probe's push
  instant), and on the undisturbed walk of each case (no push, ``search`` null)
  ``gait_instants`` (JSON {name: t (s)}, :func:`.physics.instants_row`).

File metadata: ``format_version`` (:data:`FORMAT_VERSION`), ``study`` (the study file's
text), ``study_sha256``, ``study_name``, ``kind``, ``library_version``.

Rows are written by rewriting the whole file to a temporary name and renaming it
(:class:`TableWriter`): a reader, or an interrupted study, sees a complete table.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..exceptions import RunFileError
from .study import PHYSICS_KINDS

FORMAT_VERSION = 1
FILE_NAME = "study.parquet"

SCHEMA = pa.schema(
    [
        ("key", pa.string()),
        ("index", pa.int64()),
        ("kind", pa.string()),
        ("planner", pa.string()),
        ("scenario", pa.string()),
        ("duration", pa.float64()),
        ("v_x", pa.float64()),
        ("v_y", pa.float64()),
        ("push_start", pa.float64()),
        ("push_duration", pa.float64()),
        ("push_fx", pa.float64()),
        ("push_fy", pa.float64()),
        ("push_magnitude", pa.float64()),
        ("push_angle", pa.float64()),
        ("search", pa.int64()),
        ("search_key", pa.string()),
        ("round", pa.int64()),
        ("probe", pa.int64()),
        ("exit_class", pa.string()),
        ("reason", pa.string()),
        ("survived", pa.bool_()),
        ("fall_time", pa.float64()),
        ("t_end", pa.float64()),
        ("knots", pa.int64()),
        ("tracking_error", pa.float64()),
        ("tracking_rel_error", pa.float64()),
        ("min_zmp_margin_square_hull", pa.float64()),
        ("min_zmp_margin_point_polygon", pa.float64()),
        ("mpc_time_median_ms", pa.float64()),
        ("mpc_time_max_ms", pa.float64()),
        ("recovered_knots", pa.int64()),
        ("clipped_segments", pa.int64()),
        ("wall_s", pa.float64()),
        ("started", pa.float64()),
        ("worker", pa.string()),
    ]
)
#: The columns of the simulation in the table of a ``physics`` study (after :data:`SCHEMA`;
#: their meaning and units: :data:`.physics.PHYSICS_FIGURES`).
PHYSICS_SCHEMA = pa.schema(
    [
        ("sim_fell", pa.bool_()),
        ("sim_time", pa.float64()),
        ("base_height_drop_max", pa.float64()),
        ("tilt_max_deg", pa.float64()),
        ("tilt_error_max_deg", pa.float64()),
        ("slip_max", pa.float64()),
        ("sliding_max", pa.float64()),
        ("com_err_max", pa.float64()),
        ("com_err_rms", pa.float64()),
        ("cop_margin_min", pa.float64()),
        ("tick_median_ms", pa.float64()),
        ("tick_p99_ms", pa.float64()),
        ("mpc_step_median_ms", pa.float64()),
        ("wall_per_simulated", pa.float64()),
    ]
)
#: Columns that measure the run, not the walk (wall-clock): excluded when rows are compared.
RUN_COLUMNS = (
    "wall_s",
    "started",
    "worker",
    "mpc_time_median_ms",
    "mpc_time_max_ms",
    "tick_median_ms",
    "tick_p99_ms",
    "mpc_step_median_ms",
    "wall_per_simulated",
)


def table_path(out: Path | str) -> Path:
    return Path(out) / FILE_NAME


def metadata(study, version: str) -> dict[str, str]:
    """The file metadata of ``study`` (a :class:`.study.Study`)."""
    return {
        "format_version": str(FORMAT_VERSION),
        "study": study.text,
        "study_sha256": study.sha256,
        "study_name": study.name,
        "kind": study.kind,
        "library_version": version,
    }


def to_table(rows: list[dict[str, Any]], meta: dict[str, str]) -> pa.Table:
    """The rows as a pyarrow Table of :data:`SCHEMA` plus their ``params.*`` columns, in the
    study's order (case, then search, round, probe), whatever order they completed in."""
    rows = sorted(rows, key=row_order)
    fields = list(SCHEMA) + (list(PHYSICS_SCHEMA) if meta.get("kind") in PHYSICS_KINDS else [])
    fixed = {f.name for f in fields}
    extra = sorted({k for r in rows for k in r if k not in fixed})
    cols = {f.name: pa.array([r.get(f.name) for r in rows], type=f.type) for f in fields}
    for name in extra:
        values = [r.get(name) for r in rows]
        cols[name] = pa.array(_uniform(values))
    table = pa.table(cols)
    return table.replace_schema_metadata({k.encode(): v.encode() for k, v in meta.items()})


def row_order(row: dict) -> tuple:
    """Sort key of a row: case index, then search, round and probe (push studies)."""
    return tuple(
        -1 if row.get(k) is None else row[k] for k in ("index", "search", "round", "probe")
    )


def _uniform(values: list) -> list:
    """Ints among floats as floats (a TOML ``3`` and ``3.5`` in one column)."""
    if any(isinstance(v, float) for v in values):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in values]
    return values


def write_table(path: Path, rows: list[dict[str, Any]], meta: dict[str, str]) -> Path:
    """Write ``rows`` to ``path`` atomically (temporary file in its directory + os.replace)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        pq.write_table(to_table(rows, meta), tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_table(path: Path | str) -> tuple[pa.Table, dict[str, str]]:
    """(table, metadata) of a study table; RunFileError naming the file if it is missing, not
    Parquet, not a study table or of another ``format_version``."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(path, "study table not found")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise RunFileError(path, f"not a readable Parquet file: {exc}") from None
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    if "format_version" not in meta or "study" not in meta:
        raise RunFileError(path, "not a study table (no format_version / study in its metadata)")
    if meta["format_version"] != str(FORMAT_VERSION):
        raise RunFileError(
            path, f"format_version {meta['format_version']}, this version reads {FORMAT_VERSION}"
        )
    fields = list(SCHEMA) + (list(PHYSICS_SCHEMA) if meta.get("kind") in PHYSICS_KINDS else [])
    missing = [f.name for f in fields if f.name not in table.column_names]
    if missing:
        raise RunFileError(path, f"missing column(s) {missing}")
    return table, meta


def read_rows(path: Path | str) -> tuple[list[dict[str, Any]], dict[str, str]]:
    """(rows as dicts, metadata) of a study table (:func:`read_table`)."""
    table, meta = read_table(path)
    return table.to_pylist(), meta


class TableWriter:
    """The rows of one study table; :meth:`add` keeps a row and writes the table when the
    last write is ``every`` seconds old, :meth:`flush` writes it now (each write atomic).

    Raises:
        RuntimeError: a row whose key is already in the table (a study bug, never silenced).
    """

    def __init__(self, path: Path, meta: dict[str, str], rows=(), every: float = 1.0):
        import time

        self.path, self.meta, self.every = Path(path), meta, every
        self.rows: list[dict] = list(rows)
        self.keys = {r["key"] for r in self.rows}
        self._clock = time.monotonic
        self._last = self._clock()

    def add(self, row: dict) -> None:
        if row["key"] in self.keys:
            raise RuntimeError(f"row {row['key']} (case {row['index']}) delivered twice")
        self.keys.add(row["key"])
        self.rows.append(row)
        if self._clock() - self._last >= self.every:
            self.flush()

    def flush(self) -> None:
        """Write every row kept (the existing ones and those added) to the table."""
        write_table(self.path, self.rows, self.meta)
        self._last = self._clock()


def study_text(path: Path | str) -> str:
    """The study file's text stored in a table (to rebuild the study from the table alone)."""
    return read_table(path)[1]["study"]


def describe(meta: dict[str, str]) -> str:
    """One line naming the study of a table's metadata."""
    return json.dumps({k: meta[k] for k in ("study_name", "kind", "library_version") if k in meta})

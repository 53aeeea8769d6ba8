"""The ``summary.json`` format: a walk's parameters, QP size, scenario and figures.

One schema (:data:`SCHEMA`, the top-level keys), one dataclass (:class:`RunSummary`), one
writer (:func:`write_summary`) and one reader (:func:`read_summary`). Its content is computed
by the walk (:func:`centauro_gait.walk.output.walk_summary`); the IK reads ``params`` only
(:func:`read_params`), the physics check ``pushes``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..exceptions import CentauroGaitError, RunFileError
from ..planning.params import Params
from .manifest import RUN_KEY, hash_files, new_run
from .storage import VERSION_KEY, read_text, write_text

#: Version of the format, stored in the file under ``format_version``.
FORMAT_VERSION = 1

#: File name inside a run directory.
FILE_NAME = "summary.json"

#: Top-level key → meaning (units in the meaning). Keys not listed are the walk's ``extra``.
SCHEMA: dict[str, str] = {
    "scenario": "scenario name (null: not walked from a scenario, e.g. the IK's test crawl)",
    "duration": "scenario duration (s); null as for scenario",
    "n_variables": "QP variables of the first MPC iteration (0: no MPC)",
    "n_inequalities": "QP inequality rows of the first iteration",
    "n_equalities": "QP equality rows of the first iteration",
    "solver": "QP solver name (null: no MPC)",
    "params": "every planning.params.Params field (units in Params)",
    "segments": "velocity segments [{'start' (s), 'v' (m/s, 2)}]",
    "pushes": "pushes [{'start' (s), 'duration' (s), 'force' (N, 2)}] at the CoM",
    "figures": "walk.metrics.walk_figures of the run ({} when no knot was walked)",
    "fall": "{'t' (s), 'reason', 'kind' ('fall' or 'solver')} when the walk stopped early (the "
    "files hold the partial walk up to there), else null",
    "recovered_knots": "knots planned by the soft (recovery) QP",
    "verdict": "runs.verdict.verdict of the walk (and, after 'simulate', of its simulation): "
    "{'status', 'checks': {name: {'value', 'threshold', 'unit', 'status', 'what'}}, "
    "'thresholds'}; null when not judged",
    RUN_KEY: "run manifest {'id', 'created', 'version', 'files': {name: sha256}} "
    "(runs.manifest.SCHEMA)",
}


@dataclass(frozen=True)
class RunSummary:
    """Content of ``summary.json``; fields are the keys of :data:`SCHEMA`.

    Attributes:
        params: :meth:`Params.to_dict` of the run (the only key the IK needs).
        verdict: :func:`centauro_gait.runs.verdict.verdict` of the run (None: not judged).
        extra: Further top-level keys of the walk (``planner``, ``partitions``, ...).
        run: The run manifest (:class:`~centauro_gait.runs.manifest.RunManifest` as a dict);
            None before the summary is first written (:func:`write_summary` creates it).
    """

    params: dict
    scenario: str | None = None
    duration: float | None = None
    n_variables: int = 0
    n_inequalities: int = 0
    n_equalities: int = 0
    solver: str | None = None
    segments: list = field(default_factory=list)
    pushes: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    fall: dict | None = None
    recovered_knots: int = 0
    verdict: dict | None = None
    extra: dict = field(default_factory=dict)
    run: dict | None = None

    def to_dict(self) -> dict:
        """The JSON object of the file (without ``format_version``)."""
        return {**{k: getattr(self, k) for k in SCHEMA}, **self.extra}

    @classmethod
    def from_dict(cls, data: dict) -> RunSummary:
        known = {k: data[k] for k in SCHEMA if k in data}
        extra = {k: v for k, v in data.items() if k not in SCHEMA and k != VERSION_KEY}
        return cls(**known, extra=extra)

    def make_params(self) -> Params:
        """:class:`Params` of ``params`` (unknown keys ignored); ParameterError if invalid."""
        return params_from_summary(self)


def params_from_summary(summary: RunSummary | dict) -> Params:
    """:class:`Params` from the ``"params"`` of a summary (unknown keys ignored)."""
    raw = summary.params if isinstance(summary, RunSummary) else summary.get("params", {})
    if not isinstance(raw, dict):
        raise RunFileError(FILE_NAME, f"'params' must be an object, got {type(raw).__name__}")
    known = set(Params.field_names())
    return Params(**{k: v for k, v in raw.items() if k in known})


def jsonable(obj):
    """``json.dumps`` default: numpy scalars and arrays as Python numbers and lists."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def summary_path(run_dir: Path | str) -> Path:
    """``run_dir/summary.json``."""
    return Path(run_dir) / FILE_NAME


#: Files of a walk hashed into the manifest of a new run by :func:`write_summary`.
NEW_RUN_FILES = ("trajectory.npz",)


def write_summary(run_dir: Path | str, summary: RunSummary) -> Path:
    """Write ``run_dir/summary.json`` atomically; return its path.

    A summary without a run (``summary.run is None``: a new walk) gets a new run manifest
    (:func:`centauro_gait.runs.manifest.new_run`) holding the sha256 of the walk's files
    already written (:data:`NEW_RUN_FILES`, i.e. ``trajectory.npz``, written first).
    """
    data = {VERSION_KEY: FORMAT_VERSION, **summary.to_dict()}
    if data[RUN_KEY] is None:
        data[RUN_KEY] = new_run(hash_files(run_dir, NEW_RUN_FILES)).to_dict()
    return write_text(summary_path(run_dir), json.dumps(data, indent=2, default=jsonable))


def read_summary(run_dir: Path | str) -> RunSummary:
    """Content of ``run_dir/summary.json``.

    Raises:
        RunFileError: missing, unreadable or truncated JSON; not an object; no or another
            ``format_version``; no ``params`` object.
    """
    path = summary_path(run_dir)
    text = read_text(path, hint=" (run 'centauro-gait walk' first)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RunFileError(path, f"not valid JSON (truncated?): {exc}") from exc
    if not isinstance(data, dict):
        raise RunFileError(path, f"must hold a JSON object, got {type(data).__name__}")
    if VERSION_KEY not in data:
        raise RunFileError(path, f"no {VERSION_KEY!r}: written by an older version; write it again")
    if data[VERSION_KEY] != FORMAT_VERSION:
        got = data[VERSION_KEY]
        raise RunFileError(path, f"{VERSION_KEY} {got!r}, this version reads {FORMAT_VERSION}")
    if not isinstance(data.get("params"), dict):
        raise RunFileError(path, "'params' must be an object")
    return RunSummary.from_dict(data)


def write_verdict(run_dir: Path | str, verdict: dict) -> Path:
    """Replace the ``verdict`` of ``run_dir/summary.json`` (the rest, manifest included,
    unchanged); return its path."""
    return write_summary(run_dir, replace(read_summary(run_dir), verdict=verdict))


def read_params(run_dir: Path | str) -> Params:
    """:class:`Params` of ``run_dir/summary.json``; RunFileError if the file or a value is bad."""
    summ = read_summary(run_dir)
    try:
        return summ.make_params()
    except CentauroGaitError as exc:
        raise RunFileError(summary_path(run_dir), f"invalid params: {exc}") from exc

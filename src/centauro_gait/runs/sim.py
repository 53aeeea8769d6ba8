"""The ``sim.npz`` format and its ``sim_summary.json``: the record of a MuJoCo physics check.

N samples at the reference rate (fewer than ``joints.npz`` when the robot fell). Everything
leg-indexed follows the report's order (FL, FR, RR, RL); quaternions are (x, y, z, w);
vectors are in the world frame. ``sim_summary.json`` holds the figures of
:func:`centauro_gait.physics.evaluation.sim_figures` and ``format_version``.

One schema (:data:`SCHEMA`), one dataclass (:class:`SimFile`), one writer (:func:`write_sim`,
both files) and one reader per file (:func:`read_sim`, :func:`read_sim_summary`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import RunFileError
from .storage import VERSION_KEY, Field, read_npz, read_text, write_npz, write_text
from .summary import jsonable

#: Version of the format, stored in both files under ``format_version``.
FORMAT_VERSION = 1

#: File names inside a run directory.
FILE_NAME = "sim.npz"
SUMMARY_NAME = "sim_summary.json"

#: Key of the run id in sim_summary.json (and in sim.npz).
RUN_ID_KEY = "run_id"

#: key → shape (N samples, nq, nj actuated joints), unit, meaning. Order of the file.
SCHEMA: dict[str, Field] = {
    "t": Field(("N",), "s", "sample times"),
    "base_pos": Field(("N", 3), "m", "pelvis position"),
    "base_quat": Field(("N", 4), "-", "pelvis orientation (x, y, z, w)"),
    "com": Field(("N", 3), "m", "whole-body CoM"),
    "contact_forces": Field(("N", 4, 3), "N", "floor force on each wheel"),
    "contact": Field(("N", 4), "-", "normal force above SimParams.contact_threshold", "bool"),
    "q": Field(("N", "nq"), "m, -, rad", "configurations (Pinocchio layout)"),
    "contact_pos": Field(("N", 4, 3), "m", "force-weighted contact point; NaN without contact"),
    "wheel_pos": Field(("N", 4, 3), "m", "ground points contact_i of the wheels"),
    "tau": Field(("N", "nj"), "N·m", "joint torques applied (after the effort limits)"),
    "cop": Field(("N", 2), "m", "centre of pressure of the wheel forces; NaN without contact"),
    "com_ref": Field(("N", 3), "m", "planned CoM (joints.npz com_ref)"),
    "planned_forces": Field(
        ("N", 4, 3),
        "N",
        "wheel forces of the controller: the wbid QP's or the pd feed-forward distribution; "
        "absent with the pd controller without feed-forward",
        required=False,
    ),
    "slide_vel": Field(("N", 4, 3), "m/s", "velocity of the wheel's material point at contact"),
    "run_id": Field((), "-", "id of the run (summary.json 'run') of the joints played", kind="str"),
}


@dataclass
class SimFile:
    """Content of ``sim.npz`` (N samples); the fields are the keys of :data:`SCHEMA`.

    Attributes:
        t: (N,) times (s).
        base_pos: (N, 3) pelvis position (m). base_quat: (N, 4) its orientation (x, y, z, w).
        com: (N, 3) whole-body CoM (m).
        contact_forces: (N, 4, 3) floor force on each wheel (N). contact: (N, 4) bool.
        q: (N, nq) simulated configurations (Pinocchio layout).
        contact_pos: (N, 4, 3) force-weighted contact points (m; NaN without contact).
        wheel_pos: (N, 4, 3) wheel ground points ``contact_i`` (m).
        tau: (N, nj) joint torques applied (N·m).
        cop: (N, 2) centre of pressure (m; NaN when nothing touches).
        com_ref: (N, 3) planned CoM (m).
        planned_forces: (N, 4, 3) controller's wheel forces (N), None when there are none.
        slide_vel: (N, 4, 3) sliding velocity of the wheels at their contacts (m/s).
        run_id: Id of the run of the joints played (``""``: none); also in sim_summary.json.
    """

    t: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    com: np.ndarray
    contact_forces: np.ndarray
    contact: np.ndarray
    q: np.ndarray
    contact_pos: np.ndarray
    wheel_pos: np.ndarray
    tau: np.ndarray
    cop: np.ndarray
    com_ref: np.ndarray
    slide_vel: np.ndarray
    planned_forces: np.ndarray | None = None
    run_id: str = ""

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the file, keys of :data:`SCHEMA` (optional ones when known)."""
        return {k: np.asarray(getattr(self, k)) for k in SCHEMA if getattr(self, k) is not None}


def sim_path(run_dir: Path | str) -> Path:
    """``run_dir/sim.npz``."""
    return Path(run_dir) / FILE_NAME


def sim_summary_path(run_dir: Path | str) -> Path:
    """``run_dir/sim_summary.json``."""
    return Path(run_dir) / SUMMARY_NAME


def write_sim(run_dir: Path | str, sim: SimFile, summary: dict) -> dict[str, Path]:
    """Write ``sim.npz`` and ``sim_summary.json`` (``summary``, ``format_version`` and the
    ``run_id`` of ``sim``) into ``run_dir`` atomically; return their paths (``"npz"``,
    ``"summary"``)."""
    npz = write_npz(sim_path(run_dir), sim.arrays(), FORMAT_VERSION, compressed=True)
    data = {VERSION_KEY: FORMAT_VERSION, **summary, RUN_ID_KEY: str(sim.run_id)}
    text = json.dumps(data, indent=2, default=jsonable)
    return {"npz": npz, "summary": write_text(sim_summary_path(run_dir), text)}


def read_sim(run_dir: Path | str) -> SimFile:
    """Content of ``run_dir/sim.npz``.

    Raises:
        RunFileError: missing, truncated or not an .npz; no or another ``format_version``;
            a key missing; a wrong shape.
    """
    a = read_npz(sim_path(run_dir), SCHEMA, FORMAT_VERSION, hint=" (run 'centauro-gait simulate')")
    a["contact"] = a["contact"].astype(bool)
    a["run_id"] = str(a["run_id"])
    return SimFile(**a)


def read_sim_summary(run_dir: Path | str) -> dict:
    """The figures of ``run_dir/sim_summary.json`` (without ``format_version``; with the
    ``run_id``).

    Raises:
        RunFileError: missing or not JSON; no or another ``format_version``.
    """
    path = sim_summary_path(run_dir)
    try:
        data = json.loads(read_text(path, hint=" (run 'centauro-gait simulate')"))
    except json.JSONDecodeError as exc:
        raise RunFileError(path, f"not JSON: {exc}") from exc
    if not isinstance(data, dict) or data.get(VERSION_KEY) != FORMAT_VERSION:
        got = data.get(VERSION_KEY) if isinstance(data, dict) else None
        raise RunFileError(path, f"{VERSION_KEY} {got!r}, this version reads {FORMAT_VERSION}")
    return {k: v for k, v in data.items() if k != VERSION_KEY}

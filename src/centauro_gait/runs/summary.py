"""Files of a walk: ``trajectory.npz`` and ``summary.json`` (names read by other tools)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..walk.metrics import walk_figures
from ..walk.runner import Trajectory


def summary(traj: Trajectory) -> dict:
    """QP size, solver, all parameters and figures of the run."""
    return {
        "scenario": traj.scenario.name,
        "duration": traj.scenario.duration,
        "n_variables": traj.n_variables,
        "n_inequalities": traj.n_inequalities,
        "n_equalities": traj.n_equalities,
        "solver": traj.solver,
        "params": traj.params.to_dict(),
        "segments": [{"start": s.start, "v": list(s.v)} for s in traj.scenario.segments],
        "pushes": [
            {"start": p.start, "duration": p.duration, "force": list(p.force)}
            for p in traj.scenario.pushes
        ],
        "figures": walk_figures(traj) if len(traj.t) else {},
        "fall": traj.fall,
        "recovered_knots": int(np.sum(traj.recovered)) if traj.recovered is not None else 0,
        **traj.extra,
    }


def write_walk(traj: Trajectory, out: Path) -> dict:
    """Write ``out/trajectory.npz`` and ``out/summary.json``; return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "trajectory.npz", **traj.arrays())
    summ = summary(traj)
    (out / "summary.json").write_text(json.dumps(summ, indent=2, default=_jsonable))
    return summ


def _jsonable(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj)}")

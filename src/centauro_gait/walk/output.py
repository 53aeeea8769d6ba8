"""What a walk leaves in its directory: ``trajectory.npz`` and ``summary.json``.

The formats are :mod:`centauro_gait.runs.trajectory` and :mod:`centauro_gait.runs.summary`;
this module computes the summary's content from a walk (:func:`walk_summary`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..runs.summary import RunSummary, write_summary
from ..runs.trajectory import write_trajectory
from ..runs.verdict import verdict
from .metrics import walk_figures
from .runner import Trajectory


def walk_summary(traj: Trajectory) -> RunSummary:
    """QP size, solver, all parameters, scenario and figures of the run.

    ``fall`` is ``{"t" (s), "reason", "kind"}`` (``kind``: ``"fall"`` from the detector,
    :mod:`centauro_gait.walk.safety`; ``"solver"``: no QP solution) or None; the figures are
    those of the knots walked before it. ``figures["max_zmp_outside_point_polygon_continuous"]``
    (m) is how far the executed ZMP went outside the wheels' polygon, knots and between knots
    (not a fall for ``support="report"``, whose model allows it). ``verdict``: the plan's
    checks of :func:`centauro_gait.runs.verdict.verdict` (fall, ZMP margin).
    """
    sc = traj.scenario
    figures = walk_figures(traj) if len(traj.t) else {}
    fall = _fall_entry(traj.fall)
    return RunSummary(
        scenario=sc.name,
        duration=sc.duration,
        n_variables=traj.n_variables,
        n_inequalities=traj.n_inequalities,
        n_equalities=traj.n_equalities,
        solver=traj.solver,
        params=traj.params.to_dict(),
        segments=[{"start": s.start, "v": list(s.v)} for s in sc.segments],
        pushes=[
            {"start": p.start, "duration": p.duration, "force": list(p.force)} for p in sc.pushes
        ],
        figures=figures,
        fall=fall,
        verdict=verdict({"fall": fall, "figures": figures}),
        recovered_knots=int(np.sum(traj.recovered)) if traj.recovered is not None else 0,
        extra=dict(traj.extra),
    )


def _fall_entry(fall: dict | None) -> dict | None:
    """``fall`` with its three keys (t as a float, kind ``"fall"`` unless given)."""
    if fall is None:
        return None
    return {"t": float(fall["t"]), "reason": str(fall["reason"]), "kind": fall.get("kind", "fall")}


def write_walk(traj: Trajectory, out: Path | str) -> dict:
    """Write ``out/trajectory.npz`` and ``out/summary.json``; return the summary as a dict."""
    write_trajectory(out, traj)
    summ = walk_summary(traj)
    write_summary(out, summ)
    return summ.to_dict()

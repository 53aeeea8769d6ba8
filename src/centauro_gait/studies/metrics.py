"""Extra figures of a study's walks: ``[study] metrics = ["NAME", ...]``.

Each name is a function of the walk's :class:`~centauro_gait.walk.runner.Trajectory` returning a
JSON-serialisable dict; the row's ``metrics`` column holds ``{NAME: that dict}`` as JSON (so a
benchmark's own figures come from the table too). Built in (:data:`BUILTIN`):

- ``walk_figures``: :func:`centauro_gait.walk.metrics.walk_figures` whole (tracking of every
  segment, ZMP margins and violations, solve times);
- ``lateral``: :func:`lateral_figures` (the partition comparison of docs/lateral.md).

Any other name is ``"module:function"``, imported on the worker (it must be importable there).
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from typing import Any

import numpy as np

from ..exceptions import ScenarioError


def lateral_figures(tr) -> dict[str, Any]:
    """Per axis over the second half of every walking segment: RMS error of the zero-phase
    0.2 Hz low-pass filtered CoM velocity (as in the report's Fig 2) and peak-to-peak of the
    raw velocity (m/s); the mean speed along the reference relative to it (signed, the worst
    segment); the largest ZMP jump between knots (m); knots with the ZMP outside the δp-square
    hull / the point-contact polygon; the worst footspan violation (m, eq. 26); the partitions
    used ((t, mode) of every switch); the median MPC time (ms)."""
    from ..legs import FOOTSPAN_PAIRS
    from ..walk.metrics import zmp_margins
    from ..walk.plots import lowpass

    p = tr.params
    vf = lowpass(tr.com_vel, p.dt)
    err, osc, bias = np.zeros(2), np.zeros(2), 0.0
    for start, end, v in tr.scenario.segment_bounds():
        if not np.any(v):
            continue
        sel = (tr.t >= 0.5 * (start + end)) & (tr.t < end)
        if not np.any(sel):  # the walk fell before this segment's second half
            continue
        err = np.maximum(err, np.sqrt(np.mean((vf[sel] - v) ** 2, axis=0)))
        osc = np.maximum(osc, np.ptp(tr.com_vel[sel], axis=0))
        along = float(np.mean(tr.com_vel[sel] @ v) / (v @ v)) - 1.0
        bias = along if abs(along) > abs(bias) else bias
    m_sq, m_pt = zmp_margins(tr.zmp, tr.feet, tr.stance, p.delta_p)
    fs = 0.0
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = p.footspan_bounds(idx)
        d = tr.footholds[:, i] - tr.footholds[:, j]
        fs = max(fs, float(np.max(lo - d)), float(np.max(d - hi)))
    return {
        "filtered_rms_error": err.tolist(),
        "oscillation_p2p": osc.tolist(),
        "mean_speed_error": bias,
        "max_zmp_jump": float(np.linalg.norm(np.diff(tr.zmp, axis=0), axis=1).max()),
        "square_hull_violations": int((m_sq < -1e-6).sum()),
        "point_polygon_violations": int((m_pt < -1e-6).sum()),
        "footspan_violation": max(fs, 0.0),
        "recovered_knots": int(np.sum(tr.recovered)),
        "fall": tr.fall,
        "partitions": tr.extra.get("partitions", []),
        "mpc_median_ms": float(np.median(tr.mpc_time) * 1e3),
    }


def _walk_figures(tr) -> dict[str, Any]:
    from ..walk.metrics import walk_figures

    return walk_figures(tr)


BUILTIN: dict[str, Callable] = {"walk_figures": _walk_figures, "lateral": lateral_figures}


def check_names(names: Any, where: str = "[study] metrics") -> tuple[str, ...]:
    """The metric names of a study file: built-in names or ``module:function``."""
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
        raise ScenarioError(f"{where} must be a list of names, got {names!r}")
    for n in names:
        if n not in BUILTIN and ":" not in n:
            raise ScenarioError(
                f"{where}: unknown metrics {n!r}; built in: {sorted(BUILTIN)}, or 'module:function'"
            )
    return tuple(names)


def resolve(name: str) -> Callable:
    if name in BUILTIN:
        return BUILTIN[name]
    module, _, func = name.partition(":")
    return getattr(importlib.import_module(module), func)


def compute(names: tuple[str, ...], traj) -> str:
    """The ``metrics`` column of a walk: JSON of ``{name: figures}``."""
    out = {n: resolve(n)(traj) for n in names}
    return json.dumps(out, sort_keys=True, default=float, allow_nan=True)

"""The verdict of a run: pass / warn / fail against documented thresholds.

``walk`` judges the plan (fall, ZMP margin), ``simulate`` and ``walk --physics`` add the
simulated robot (fall, stance-wheel slip, CoM error, tilt). The verdict is stored in
``summary.json`` under ``verdict`` (:data:`centauro_gait.runs.summary.SCHEMA`) and printed at
the end of the command (:func:`format_verdict`). Layout::

    {"status": "pass" | "warn" | "fail",
     "checks": {name: {"value", "threshold", "unit", "status", "what"}}}

A check fails only for a fall (a fallen walk or robot is never "pass"); a figure beyond its
threshold warns; the overall status is the worst of the checks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

#: Check statuses, best first.
STATUSES = ("pass", "warn", "fail")


@dataclass(frozen=True)
class Thresholds:
    """Limits of the verdict's checks.

    Attributes:
        zmp_margin: Smallest planned ZMP margin inside the wheels' point polygon (m), the
            walk's ``figures.min_zmp_margin_point_polygon``; below it warns (negative: the
            plan leaves the wheels' polygon, e.g. with ``support="report"``).
        slip: Largest ground-point slip of a wheel during its planned stance (m),
            ``sim_summary.json`` ``slip_max``: the 1 cm target of the physics check.
        com_error: Largest |simulated CoM − planned CoM| (m), ``com_err_max``.
        tilt: Largest base tilt off the planned orientation (deg), ``tilt_error_max_deg``.
    """

    zmp_margin: float = 0.0
    slip: float = 0.010
    com_error: float = 0.020
    tilt: float = 5.0


DEFAULT = Thresholds()


def _check(value, threshold, unit: str, what: str, op: str) -> dict:
    """A figure against its threshold (``op``: ``">="`` or ``"<="``); no value: warn."""
    ok = value is not None and (value >= threshold if op == ">=" else value <= threshold)
    return {
        "value": value,
        "threshold": threshold,
        "op": op,
        "unit": unit,
        "status": "pass" if ok else "warn",
        "what": what,
    }


def _fall(fall: dict | None, what: str) -> dict:
    return {
        "value": None if fall is None else float(fall["t"]),
        "threshold": None,
        "op": "none",
        "unit": "s",
        "status": "pass" if fall is None else "fail",
        "what": what if fall is None else f"falls: {fall.get('reason', '')}",
    }


def _overall(checks: dict) -> dict:
    worst = max((STATUSES.index(c["status"]) for c in checks.values()), default=0)
    return {"status": STATUSES[worst], "checks": checks}


def walk_checks(summary: dict, th: Thresholds = DEFAULT) -> dict:
    """The checks of a walk's ``summary.json`` content: ``fall`` and ``zmp_margin``."""
    checks = {"fall": _fall(summary.get("fall"), "the walk (MPC) does not fall")}
    margin = (summary.get("figures") or {}).get("min_zmp_margin_point_polygon")
    what = "smallest planned ZMP margin in the wheels' polygon"
    checks["zmp_margin"] = _check(margin, th.zmp_margin, "m", what, ">=")
    return checks


def sim_checks(figures: dict, th: Thresholds = DEFAULT) -> dict:
    """The checks of a simulation's figures (``sim_summary.json``): ``sim_fall``, ``slip``,
    ``com_error``, ``tilt``."""
    fall = figures.get("fall") if figures.get("falls") else None
    out = {"sim_fall": _fall(fall, "the simulated robot does not fall")}
    for name, key, limit, unit, what in (
        ("slip", "slip_max", th.slip, "m", "largest stance-wheel ground-point slip"),
        ("com_error", "com_err_max", th.com_error, "m", "largest |CoM sim - plan|"),
        ("tilt", "tilt_error_max_deg", th.tilt, "deg", "largest base tilt off the plan"),
    ):
        out[name] = _check(figures.get(key), limit, unit, what, "<=")
    return out


def verdict(summary: dict, sim_figures: dict | None = None, th: Thresholds = DEFAULT) -> dict:
    """The verdict of a walk (``summary``: the content of its ``summary.json``) and, when
    given, of its simulation (``sim_figures``)."""
    checks = walk_checks(summary, th)
    if sim_figures is not None:
        checks.update(sim_checks(sim_figures, th))
    return {**_overall(checks), "thresholds": asdict(th)}


def _shown(c: dict) -> str:
    if c["op"] == "none":  # a fall
        return "none" if c["value"] is None else f"at t = {c['value']:.2f} s"
    scale, unit, fmt = (1e3, "mm", ".1f") if c["unit"] == "m" else (1.0, c["unit"], ".2f")
    value = "n/a" if c["value"] is None else f"{c['value'] * scale:{fmt}} {unit}"
    return f"{value} (limit {c['op']} {c['threshold'] * scale:{fmt}} {unit})"


def format_verdict(v: dict) -> str:
    """A few lines for the terminal: the overall status, then one line per check."""
    lines = [f"verdict: {v['status'].upper()} (thresholds: centauro_gait.runs.verdict.Thresholds)"]
    for name, c in v["checks"].items():
        lines.append(f"  {c['status']:4}  {name:10}  {_shown(c):34}  {c['what']}")
    return "\n".join(lines)

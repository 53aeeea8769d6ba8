"""Independent checker of a walk's run directory (``trajectory.npz`` + ``summary.json``).

Written for ``benchmarks/sweep_random.py``: it reads the two files with ``numpy.load`` and
``json`` only (not the library's readers, planner or QP matrices) and checks the executed motion
with shapely geometry built from the written feet:

* ``file``: both files readable, every key of the trajectory present with K rows;
* ``nonfinite``: every array and the summary's fall time finite;
* ``records``: the rows follow from each other: the state at knot k+1 is the exact integral of
  (c, ċ, c̈)_k under the constant jerk ``jerk[k]`` and the push ``push_acc[k]`` (1e-6 in m, m/s,
  m/s²), the written ZMP is c - c̈/ω² (1e-9 m) and t_k = k Δt; without this the reconstruction
  between knots below would not be the executed motion;
* ``stance``: at least three feet stand at every knot;
* ``zmp_knot``: the ZMP z = c - c̈/ω² at every knot inside the support by at most
  ``zmp_tol`` (1 mm): the wheels' point polygon of the stance feet (convex hull of the points)
  for ``support="point"``/``"hybrid"``, the hull of the δp-squares for ``support="report"``
  (whose model lets the ZMP leave the wheels' polygon: that excursion is reported as a figure,
  ``max_outside_wheels``, not a violation);
* ``zmp_between``: the same on a grid of ``substeps`` instants inside every interval, with
  z(s) = c(s) - c̈(s)/ω², c(s) = c + ċ s + (c̈ + a) s²/2 + u s³/6, c̈(s) = c̈ + u s (u the
  jerk, a the push acceleration of the interval, which moves the CoM but is not a contact
  force); the end of the last interval (the state at the fall time, or at the end) is checked
  with the last knot's feet. A leg whose stance flag changes over an interval lifts off or
  lands at the crawl's event times (slot i of T/4: lift-off at i T/4 + (β - 3/4) T, touchdown at
  (i+1) T/4, Section 5); when T/4 and (β - 3/4) T are whole multiples of Δt every event, those of
  strides shortened by whole Δt (``stride_mode="speed"``) included, lies on a knot: at the end of
  the interval (a lifting leg stands over it, a landing one does not); with no such event inside
  the interval the leg counts as not standing over the whole interval (conservative);
* ``slide``: a standing foot keeps its position over each run of stance knots (1e-9 m);
* ``footspan``: bounds (26) of Table 1 between the pairs (1,2), (4,3) (left minus right,
  ``footspan_lr_min/max``) and (2,3), (1,4) (front minus rear, ``footspan_fb_min/max``) at every
  knot where both feet stand (``footspan_tol`` = 1e-6 m, the QP solver's tolerance), in the
  body frame of the planned heading ``yaw`` when the file has one (R(ψ_k)ᵀ (p_i - p_j));
* ``dcm``: the divergent component ξ = c + ċ/ω at every knot, and at the end of the last
  interval, within :data:`DCM_BOUND` of the wheels' polygon of the stance feet and the landing
  points of the swinging ones;
* ``after_fall``: a run with ``summary["fall"]`` holds no knot at or after the fall time.

``check_run(dir)`` returns a :class:`CheckResult` with, per violated class, the first knot and
time and the worst value. Command line: ``python benchmarks/check_run.py DIR [DIR ...]``.
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import shapely

#: ZMP excursion allowed outside the support (m), as in docs/robustness.md.
ZMP_TOL = 1e-3
#: Motion allowed of a standing foot over a run of stance knots (m).
SLIDE_TOL = 1e-9
#: Footspan (26) violation allowed (m): the QP solvers' primal tolerance.
FOOTSPAN_TOL = 1e-6
#: Largest distance (m) of the DCM ξ = c + ċ/ω outside the *capture support* of a knot: the
#: wheels' point polygon of the stance feet and of the landing points of the swinging feet (their
#: position at their next stance knot in the file; a swing never landed counts only by its
#: stance feet). During a swing the DCM may leave the three-foot polygon and be caught by the
#: landing (seed 16: exit-0 walks after 148 N pushes reach 0.35 m outside the stance polygon
#: and 0.026 m outside the capture support; the falls reach 0.35-0.51 m). With the ZMP inside
#: the support, ξ̇ = ω(ξ - z) moves a DCM d outside away at >= ω d: 1.1 m/s at 0.3 m, five times
#: the fastest reference. 0.30 m is also the library's first documented bound
#: (``walk.safety.DCM_BOUND``); it is written here as a number, not imported.
DCM_BOUND = 0.30
#: Tolerances of the ``records`` class: positions (m), velocities (m/s), accelerations (m/s²).
RECORD_TOL = 1e-6
#: Tolerance of the written ZMP against c - c̈/ω² (m).
ZMP_RECORD_TOL = 1e-9

#: Footspan pairs (i, j) of Table 1 as array indices (report order FL, FR, RR, RL): p_i - p_j.
PAIRS_LR = ((0, 1), (3, 2))
PAIRS_FB = ((1, 2), (0, 3))

ROW_KEYS = ("t", "com", "com_vel", "com_acc", "zmp", "feet", "stance", "jerk", "push_acc")

#: Violation classes in the order they are checked.
CLASSES = (
    "file",
    "nonfinite",
    "records",
    "stance",
    "zmp_knot",
    "zmp_between",
    "slide",
    "footspan",
    "dcm",
    "after_fall",
)


@dataclass
class Violation:
    """First occurrence of one violation class.

    Attributes:
        kind: Class name (:data:`CLASSES`).
        knot: First knot index (for ``zmp_between``: the interval's first knot; None: no knot).
        t: Time of the first occurrence (s; inside the interval for ``zmp_between``).
        value: Size at the first occurrence (m for distances; the unit of the class).
        worst: Largest size over the run (same unit).
        count: Knots (intervals for ``zmp_between``) where it occurs.
        detail: One line naming what was found.
    """

    kind: str
    knot: int | None
    t: float | None
    value: float
    worst: float
    count: int
    detail: str


@dataclass
class CheckResult:
    """What the checker found in one run directory.

    Attributes:
        run_dir: The directory.
        knots: Knots in ``trajectory.npz`` (0 when unreadable).
        support: ``params["support"]`` of the run.
        fall: ``summary["fall"]`` (``{"t", "reason"}``) or None.
        violations: First occurrence per violated class, in :data:`CLASSES` order.
        figures: ``max_zmp_excursion`` (m, outside the checked support, knots and between),
            ``max_outside_wheels`` (m, outside the wheels' point polygon, knots and between),
            ``max_dcm_outside`` (m), ``max_speed`` (m/s), ``dcm_bound`` (m).
    """

    run_dir: str
    knots: int = 0
    support: str | None = None
    fall: dict | None = None
    violations: list[Violation] = field(default_factory=list)
    figures: dict = field(default_factory=dict)

    @property
    def clean(self) -> bool:
        return not self.violations

    @property
    def first_time(self) -> float | None:
        """Earliest time of any violation (s); None when clean or when no time applies."""
        times = [v.t for v in self.violations if v.t is not None]
        return min(times) if times else None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["first_time"] = self.first_time
        return d


def _add(res: CheckResult, kind: str, bad: np.ndarray, size: np.ndarray, t: np.ndarray, what: str):
    """Record class ``kind`` if any of ``bad`` (per knot or interval) holds."""
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return
    k = int(idx[0])
    v = Violation(kind, k, float(t[k]), float(size[k]), float(np.max(size[idx])), int(idx.size), "")
    v.detail = (
        f"{what}: {v.value:.3g} at t = {v.t:.3f} s (knot {k}), worst {v.worst:.3g}, {v.count}x"
    )
    res.violations.append(v)


def _load(run_dir: Path, res: CheckResult) -> tuple[dict, dict] | None:
    """(trajectory arrays, summary) or None with a ``file`` violation recorded."""
    try:
        with np.load(run_dir / "trajectory.npz", allow_pickle=False) as z:
            arr = {k: np.asarray(z[k]) for k in z.files}
        summ = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        params = summ["params"]
        missing = [k for k in (*ROW_KEYS, "dt") if k not in arr]
        if missing:
            raise ValueError(f"trajectory.npz lacks {missing}")
        K = len(arr["t"])
        bad = [k for k in ROW_KEYS if arr[k].shape[:1] != (K,)]
        if bad or arr["feet"].shape[1:] != (4, 2) or arr["stance"].shape[1:] != (4,):
            raise ValueError(f"trajectory.npz rows of wrong shape: {bad or ['feet/stance']}")
        for key in ("g", "h", "delta_p", "support", "T", "beta", "dt"):
            params[key]  # noqa: B018 (KeyError names the key)
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
        res.violations.append(Violation("file", None, None, math.nan, math.nan, 1, repr(exc)))
        return None
    return arr, summ


def _hulls(points: np.ndarray, mask: np.ndarray, half: tuple[float, float] | None):
    """Convex hulls (N,) of the points (N, 4, 2) where ``mask`` (N, 4); with ``half``: of the
    δp-squares (half sides) around them. Rows without a point give an empty geometry."""
    pts = points.copy()
    has = mask.any(axis=1)
    first = np.argmax(mask, axis=1)
    fill = pts[np.arange(len(pts)), first]
    pts = np.where(mask[..., None], pts, fill[:, None, :])  # duplicates leave the hull unchanged
    if half is not None:
        hx, hy = half
        corners = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
        pts = (pts[:, :, None, :] + corners[None, None]).reshape(len(pts), 16, 2)
    hull = shapely.convex_hull(shapely.multipoints(pts))
    hull[~has] = shapely.from_wkt("POLYGON EMPTY")
    return hull


def _capture_support(feet: np.ndarray, stance: np.ndarray):
    """Hulls (K,) of the stance feet and the landing points of the swinging feet (see
    :data:`DCM_BOUND`): a swinging foot stands for its position at its next stance knot."""
    feet, mask = feet.copy(), stance.copy()
    for j in range(4):
        nxt = None
        for k in range(len(stance) - 1, -1, -1):
            if stance[k, j]:
                nxt = feet[k, j]
            elif nxt is not None:
                feet[k, j], mask[k, j] = nxt, True
    return _hulls(feet, mask, None)


def _outside(z: np.ndarray, hull) -> np.ndarray:
    """Distance (N,) of the points z (N, 2) outside the hulls (0 inside; inf for empty)."""
    d = shapely.distance(hull, shapely.points(z))
    return np.where(np.isnan(d), np.inf, d)


def _interval_samples(arr: dict, p: dict, omega: float, substeps: int):
    """ZMP, feet and stance at ``substeps - 1`` instants inside every interval, plus the end.

    Returns (times (N,), interval index (N,), zmp (N, 2), feet (N, 4, 2), stance (N, 4)).
    """
    t, dt = arr["t"], float(arr["dt"])
    K = len(t)
    s = dt * np.arange(1, substeps) / substeps
    ks = np.repeat(np.arange(K), len(s))
    ss = np.tile(s, K)
    if K:  # the end of the last interval: the state at the fall or at the end of the walk
        ks, ss = np.append(ks, K - 1), np.append(ss, dt)
    c, v, a = arr["com"][ks], arr["com_vel"][ks], arr["com_acc"][ks]
    u, f = arr["jerk"][ks], arr["push_acc"][ks]
    s2 = ss[:, None]
    pos = c + v * s2 + (a + f) * s2**2 / 2 + u * s2**3 / 6
    zmp = pos - (a + u * s2) / omega**2
    tau = t[ks] + ss
    st0 = arr["stance"][ks]
    nxt = np.minimum(ks + 1, K - 1)
    st1 = arr["stance"][nxt]
    feet = arr["feet"][ks].copy()
    stance = st0 & st1
    slot, gap = p["T"] / 4.0, (p["beta"] - 0.75) * p["T"]
    on_grid = all(abs(x / dt - round(x / dt)) < 1e-6 for x in (slot, gap))
    for j in range(4):
        lift = st0[:, j] & ~st1[:, j]
        land = ~st0[:, j] & st1[:, j]
        t0, t1 = t[ks], t[ks] + dt
        # event of the crawl inside (t0, t1]: lift-off i*slot + gap, touchdown i*slot
        e_lift = np.ceil((t0 - gap) / slot - 1e-9) * slot + gap
        e_lift = np.where(e_lift <= t0 + 1e-9, e_lift + slot, e_lift)
        ok_lift = e_lift <= t1 + 1e-9
        e_land = np.ceil(t0 / slot - 1e-9) * slot
        e_land = np.where(e_land <= t0 + 1e-9, e_land + slot, e_land)
        ok_land = e_land <= t1 + 1e-9
        if on_grid:  # every event on a knot (stride shortened by whole Δt included): at t1
            e_lift, e_land = t1, t1
            ok_lift, ok_land = np.ones_like(lift), np.ones_like(land)
        stance[:, j] |= lift & ok_lift & (tau < e_lift - 1e-9)
        landed = land & ok_land & (tau >= e_land - 1e-9)
        stance[:, j] |= landed
        feet[landed, j] = arr["feet"][nxt][landed, j]
    return tau, ks, zmp, feet, stance


def _check_records(res: CheckResult, arr: dict, omega: float) -> None:
    t, dt = arr["t"], float(arr["dt"])
    c, v, a, u, f = (arr[k] for k in ("com", "com_vel", "com_acc", "jerk", "push_acc"))
    z = c - a / omega**2
    err = np.zeros(len(t))
    if len(t) > 1:
        pos = c[:-1] + v[:-1] * dt + (a[:-1] + f[:-1]) * dt**2 / 2 + u[:-1] * dt**3 / 6
        vel = v[:-1] + (a[:-1] + f[:-1]) * dt + u[:-1] * dt**2 / 2
        acc = a[:-1] + u[:-1] * dt
        e = np.stack([pos - c[1:], vel - v[1:], acc - a[1:]], axis=1)
        err[1:] = np.abs(e).max(axis=(1, 2))
    zerr = np.abs(z - arr["zmp"]).max(axis=1) if len(t) else err
    terr = np.abs(t - dt * np.arange(len(t)))
    bad = (err > RECORD_TOL) | (zerr > ZMP_RECORD_TOL) | (terr > 1e-9)
    _add(res, "records", bad, np.maximum(err, zerr), t, "rows not the integral of jerk + push")


def _check_zmp(res: CheckResult, arr: dict, p: dict, omega: float, substeps: int, dcm_bound):
    t, feet, stance = arr["t"], arr["feet"], arr["stance"]
    report = p["support"] == "report"
    half = (0.5 * p["delta_p"][0], 0.5 * p["delta_p"][1]) if report else None
    z = arr["com"] - arr["com_acc"] / omega**2
    wheels = _hulls(feet, stance, None)
    out_wheels = _outside(z, wheels)
    out = _outside(z, _hulls(feet, stance, half)) if report else out_wheels
    where = "δp-square hull" if report else "wheels' point polygon"
    _add(res, "zmp_knot", out > ZMP_TOL, out, t, f"ZMP outside the {where} (m)")
    tau, ks, zs, fs, sts = _interval_samples(arr, p, omega, substeps)
    w_s = _hulls(fs, sts, None)
    o_wheels_s = _outside(zs, w_s)
    o_s = _outside(zs, _hulls(fs, sts, half)) if report else o_wheels_s
    bad_s = o_s > ZMP_TOL
    if np.any(bad_s):
        i = int(np.flatnonzero(bad_s)[0])
        per = np.zeros(len(t))
        np.maximum.at(per, ks[bad_s], o_s[bad_s])
        n = len(np.unique(ks[bad_s]))
        v = Violation(
            "zmp_between", int(ks[i]), float(tau[i]), float(o_s[i]), float(per.max()), n, ""
        )
        v.detail = (
            f"ZMP outside the {where} between knots (m): {v.value:.3g} at t = {v.t:.4f} s "
            f"(interval {v.knot}), worst {v.worst:.3g}, {n} intervals"
        )
        res.violations.append(v)
    dcm = arr["com"] + arr["com_vel"] / omega
    capture = _capture_support(feet, stance)
    d_out = _outside(dcm, capture)
    d_end = 0.0
    if len(t):  # the end of the last interval, on the last knot's stance feet
        dt = float(arr["dt"])
        c, v, a = arr["com"][-1], arr["com_vel"][-1], arr["com_acc"][-1]
        u, f = arr["jerk"][-1], arr["push_acc"][-1]
        c1 = c + v * dt + (a + f) * dt**2 / 2 + u * dt**3 / 6
        v1 = v + (a + f) * dt + u * dt**2 / 2
        d_end = float(_outside((c1 + v1 / omega)[None], capture[-1:])[0])
    res.figures.update(
        max_zmp_excursion=float(max(out.max(initial=0.0), o_s.max(initial=0.0))),
        max_outside_wheels=float(max(out_wheels.max(initial=0.0), o_wheels_s.max(initial=0.0))),
        max_dcm_outside=float(max(d_out.max(initial=0.0), d_end)),
        dcm_bound=dcm_bound,
    )
    return d_out, d_end


def _body_frame(d: np.ndarray, yaw: np.ndarray | None) -> np.ndarray:
    """(K, 2) world vectors in the body frame of the planned heading ψ_k (R(ψ_k)ᵀ d_k)."""
    if yaw is None:
        return d
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def _check_feet(res: CheckResult, arr: dict, p: dict) -> None:
    t, feet, stance = arr["t"], arr["feet"], arr["stance"]
    n = stance.sum(axis=1)
    _add(res, "stance", n < 3, n.astype(float), t, "fewer than 3 feet stand (feet standing)")
    slide = np.zeros(len(t))
    for j in range(4):
        anchor = None
        for k in range(len(t)):
            if not stance[k, j]:
                anchor = None
                continue
            if anchor is None:
                anchor = feet[k, j]
            slide[k] = max(slide[k], float(np.abs(feet[k, j] - anchor).max()))
    _add(res, "slide", slide > SLIDE_TOL, slide, t, "a standing foot moved (m)")
    span = np.zeros(len(t))
    for pairs, lo, hi in (
        (PAIRS_LR, p["footspan_lr_min"], p["footspan_lr_max"]),
        (PAIRS_FB, p["footspan_fb_min"], p["footspan_fb_max"]),
    ):
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        for i, j in pairs:
            d = _body_frame(feet[:, i] - feet[:, j], arr.get("yaw"))
            over = np.maximum(lo - d, d - hi).max(axis=1)
            both = stance[:, i] & stance[:, j]
            span = np.maximum(span, np.where(both, over, -np.inf))
    _add(res, "footspan", span > FOOTSPAN_TOL, span, t, "footspan (26) exceeded (m)")


def check_run(run_dir: str | Path, substeps: int = 20) -> CheckResult:
    """Check the run directory ``run_dir`` (see the module docstring for the classes).

    ``substeps``: the grid inside each interval (instants s = j Δt / substeps, 0 < j < substeps).
    """
    run_dir = Path(run_dir)
    res = CheckResult(str(run_dir))
    loaded = _load(run_dir, res)
    if loaded is None:
        return res
    arr, summ = loaded
    p = summ["params"]
    res.knots, res.support, res.fall = len(arr["t"]), p["support"], summ.get("fall")
    t = arr["t"]
    floats = [k for k, a in arr.items() if a.dtype.kind == "f"]
    fin = np.ones(len(t), dtype=bool)
    for k in floats:
        if arr[k].ndim and arr[k].shape[0] == len(t):
            fin &= np.isfinite(arr[k].reshape(len(t), -1)).all(axis=1)
    whole = all(np.all(np.isfinite(arr[k])) for k in floats if arr[k].ndim == 0)
    if not whole or (res.fall and not math.isfinite(float(res.fall.get("t", math.nan)))):
        res.violations.append(Violation("nonfinite", None, None, math.nan, math.nan, 1, "dt/fall"))
    _add(res, "nonfinite", ~fin, (~fin).astype(float), t, "non-finite row")
    if not fin.all() or not whole:
        return res  # geometry of non-finite rows is meaningless; the first one is recorded
    omega = math.sqrt(p["g"] / p["h"])
    res.figures["max_speed"] = float(np.linalg.norm(arr["com_vel"], axis=1).max(initial=0.0))
    _check_records(res, arr, omega)
    _check_feet(res, arr, p)
    d_out, d_end = _check_zmp(res, arr, p, omega, substeps, DCM_BOUND)
    # the knots, then the state at the end of the last interval (the fall time, or the end)
    d_all = np.append(d_out, d_end) if len(t) else d_out
    t_all = np.append(t, t[-1] + float(arr["dt"])) if len(t) else t
    what = f"DCM outside the stance + landing polygon by > {DCM_BOUND} m"
    _add(res, "dcm", d_all > DCM_BOUND, d_all, t_all, what)
    if res.fall is not None and len(t) and t[-1] >= float(res.fall["t"]) - 1e-9:
        after = t >= float(res.fall["t"]) - 1e-9
        _add(res, "after_fall", after, t, t, "knot at or after the reported fall (s)")
    order = {c: i for i, c in enumerate(CLASSES)}
    res.violations.sort(key=lambda v: order[v.kind])
    return res


def main(argv: list[str] | None = None) -> int:
    """Check each directory given; exit 1 when any has a violation."""
    dirs = sys.argv[1:] if argv is None else argv
    bad = 0
    for d in dirs:
        r = check_run(d)
        fall = f", fall at {r.fall['t']:.2f} s" if r.fall else ""
        print(f"{d}: {r.knots} knots, support {r.support}{fall}: {'clean' if r.clean else ''}")
        for v in r.violations:
            print(f"  {v.kind}: {v.detail}")
        bad += not r.clean
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

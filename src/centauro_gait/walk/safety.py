"""Fall detector: the first sign that the executed walk is no longer balanced.

Pure functions on arrays (CoM state, feet, stance flags, jerk, push) and :class:`Params`;
no planner matrices. The runner calls :func:`check_state` before every MPC iteration and
:func:`check_knot` / :func:`check_interval` after it; :func:`first_violation` runs the same
tests over a whole written trajectory.

Support of knot k: its stance feet; of the executed interval [t_k, t_k + Δt]: the legs that
stand over the whole interval (``GaitPhase.interval_stance`` of the plan executed there, the
convention of the planner's between-knot rows, ``planning.qp.point_polygon``: where T/4 and β
put a lift-off or touchdown off the knot grid, that leg is no support in its interval). The
polygon is the convex hull of those wheels' contact points (``support="hybrid"``,
``"point"``) or of the δp-squares around them (``"report"``, whose decomposition lets the
ZMP leave the wheels' polygon by design; :func:`point_excursion` measures how far).

Tests, each giving a reason and the time of first violation:

* the ZMP z = c - c̈/ω² outside the support by more than :data:`ZMP_TOLERANCE`, at the knot
  and between knots: under constant jerk u and push acceleration a over the interval,
  z(s) = c + ċ s + (c̈ + a) s²/2 + u s³/6 - (c̈ + u s)/ω² is a cubic in s, sampled at
  :data:`INTERVAL_SAMPLES` points of [0, Δt] (spacing Δt/24 ≈ 2 ms: a crossing is dated to
  within that, and an excursion is underestimated by at most |z̈| (Δt/48)²/2, below 1 μm
  for the ZMP accelerations of the walks);
* the divergent component of motion ξ = c + ċ/ω outside the same support by more than
  :data:`DCM_BOUND` (at knots);
* a non-finite CoM state, jerk or foot; a CoM speed above :data:`SPEED_FACTOR` · |v_max|.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..legs import FOOTSPAN_PAIRS
from ..planning.params import Params

#: ZMP tolerance (m) outside the support polygon: 1 mm, the promise of docs/robustness.md.
ZMP_TOLERANCE = 1e-3

#: DCM bound (m) outside the support polygon. Between steps the DCM of a walking LIPM runs
#: ahead of the ZMP and leaves the stance triangle toward the swinging leg until it lands; a
#: push moves it by Δv/ω. ``python benchmarks/dcm_bound.py --json docs/data/dcm_bound.json``
#: measures it with the DCM and speed tests off: the ``report``/``report-push`` scenarios, six
#: random walks with pushes ≤ 80 N and 24 with one 100-150 N push (those that did not fall)
#: keep ξ within :data:`HEALTHY_DCM_EXCURSION` (0.273 m) of the polygon; the falls of that file
#: (issue 16's walks, a 1500 N push) are caught by the ZMP tests or diverge far beyond it. The
#: bound, 0.40 m, is 46 % above the largest healthy excursion.
DCM_BOUND = 0.40
#: Largest DCM excursion (m) outside the support in a walk that did not fall (102 N push).
HEALTHY_DCM_EXCURSION = 0.273

#: Last-resort speed cap: |ċ| above this factor times |v_max| (m/s) is a fall.
SPEED_FACTOR = 5.0

#: Samples of the executed ZMP cubic per interval, end points included.
INTERVAL_SAMPLES = 25

Kind = Literal["zmp", "dcm", "state", "speed", "footspan"]


@dataclass(frozen=True)
class Violation:
    """The first failed test.

    Attributes:
        t: Time (s) of the first violation.
        reason: One line saying what left what, by how much.
        test: Which test failed (``"zmp"``, ``"dcm"``, ``"state"``, ``"speed"``).
    """

    t: float
    reason: str
    test: Kind


# ------------------------------------------------------------------ geometry
def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices (n, 2) of ``points`` (monotone chain; n may be < 3)."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) < 3:
        return pts

    def half(seq):
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 1e-15:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def signed_distance(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Distance (m) of ``points`` (N, 2) to the boundary of the convex ``hull``: > 0 inside.

    Outside: minus the Euclidean distance to the polygon (a segment or point when degenerate,
    which nothing is inside of).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    v = np.asarray(hull, dtype=float)
    if len(v) == 0:
        return np.full(len(pts), -np.inf)
    a, b = v, np.roll(v, -1, axis=0)
    ab = b - a
    ap = pts[:, None, :] - a[None]
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    r = np.clip(np.einsum("nij,ij->ni", ap, ab) / ab2, 0.0, 1.0)
    dist = np.linalg.norm(ap - r[..., None] * ab[None], axis=2).min(axis=1)
    if len(v) < 3:
        return -dist
    cross = ab[None, :, 0] * ap[..., 1] - ab[None, :, 1] * ap[..., 0]
    inside = np.all(cross >= 0.0, axis=1)
    return np.where(inside, dist, -dist)


def support_hull(
    feet: np.ndarray, stance: np.ndarray, params: Params, wheels: bool = False
) -> np.ndarray:
    """Hull of the support of one knot: the wheels' polygon, or the δp-square hull for
    ``support="report"`` (``wheels=True``: always the wheels' polygon)."""
    f = np.asarray(feet, dtype=float)[np.asarray(stance, dtype=bool)]
    if params.support == "report" and not wheels:
        hx, hy = 0.5 * params.delta_p[0], 0.5 * params.delta_p[1]
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        f = (f[:, None, :] + corners[None]).reshape(-1, 2)
    return convex_hull(f)


def _where(params: Params, wheels: bool = False) -> str:
    if params.support == "report" and not wheels:
        return "the hull of the δp-squares"
    return "the wheels' polygon"


# ------------------------------------------------------------------ executed motion
def zmp_interval(
    x: np.ndarray, jerk: np.ndarray, push_acc: np.ndarray, params: Params, n: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(s (n,) s, z(s) (n, 2) m): the executed ZMP over [t_k, t_k + Δt] from state ``x``."""
    n = n or INTERVAL_SAMPLES
    s = np.linspace(0.0, params.dt, n)[:, None]
    c, v, a = x[0:2], x[2:4], x[4:6]
    u, ap = np.asarray(jerk, dtype=float), np.asarray(push_acc, dtype=float)
    com = c + v * s + (a + ap) * s**2 / 2 + u * s**3 / 6
    return s[:, 0], com - (a + u * s) / params.omega**2


def dcm(x: np.ndarray, omega: float) -> np.ndarray:
    """ξ = c + ċ/ω (m) of state(s) ``x`` (..., 6)."""
    x = np.asarray(x, dtype=float)
    return x[..., 0:2] + x[..., 2:4] / omega


def speed_cap(params: Params) -> float:
    """CoM speed (m/s) beyond which the walk counts as fallen."""
    return SPEED_FACTOR * float(np.hypot(*params.v_max))


# ------------------------------------------------------------------ the tests
def check_state(t: float, x: np.ndarray, params: Params) -> Violation | None:
    """Finite state and CoM speed under :func:`speed_cap` at time ``t`` (s)."""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return Violation(t, "the CoM state is not finite", "state")
    speed = float(np.hypot(x[2], x[3]))
    if speed > speed_cap(params):
        return Violation(
            t, f"the CoM speed {speed:.3g} m/s exceeds {speed_cap(params):.3g} m/s", "speed"
        )
    return None


#: Footspan (26) excess (m) in the body frame that the detector accepts (the QP enforces the
#: bounds to its tolerance; while turning, the feet standing still turn in the body frame).
FOOTSPAN_TOLERANCE = 1e-3


def check_footspan(
    t: float, feet: np.ndarray, stance: np.ndarray, yaw: float, params: Params
) -> Violation | None:
    """Bounds (26) of every pair of standing feet in the body frame of the heading ``yaw``
    (rad): R(ψ)ᵀ (p_i - p_j) within [lo, hi] of Table 1 by :data:`FOOTSPAN_TOLERANCE`."""
    c, s = np.cos(yaw), np.sin(yaw)
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        if not (stance[i] and stance[j]):
            continue
        d = feet[i] - feet[j]
        b = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        lo, hi = params.footspan_bounds(pidx)
        over = float(max((lo - b).max(), (b - hi).max()))
        if over > FOOTSPAN_TOLERANCE:
            return Violation(
                t,
                f"the feet {i + 1} and {j + 1} left the footspan bounds (26) by "
                f"{over * 1e3:.0f} mm in the body frame (the legs cannot reach: the feet did not "
                "follow the turn)",
                "footspan",
            )
    return None


def check_knot(
    t: float,
    x: np.ndarray,
    feet: np.ndarray,
    stance: np.ndarray,
    params: Params,
    yaw: float | None = None,
) -> Violation | None:
    """State, ZMP and DCM of knot t (s) against the support of its stance ``feet``; with the
    planned heading ``yaw`` (rad) also the footspan in the body frame (:func:`check_footspan`)."""
    bad = check_state(t, x, params)
    if bad:
        return bad
    if not np.all(np.isfinite(feet)):
        return Violation(t, "a foot position is not finite", "state")
    if yaw is not None:
        bad = check_footspan(t, feet, stance, yaw, params)
        if bad:
            return bad
    hull = support_hull(feet, stance, params)
    z = np.asarray(x[0:2]) - np.asarray(x[4:6]) / params.omega**2
    m = float(signed_distance(z, hull)[0])
    if m < -ZMP_TOLERANCE:
        return Violation(t, f"the ZMP left {_where(params)} by {-m * 1e3:.1f} mm", "zmp")
    m = float(signed_distance(dcm(x, params.omega), hull)[0])
    if m < -DCM_BOUND:
        return Violation(
            t,
            f"the DCM left {_where(params)} by {-m * 1e3:.0f} mm (bound {DCM_BOUND * 1e3:.0f} mm)",
            "dcm",
        )
    return None


def check_interval(
    t: float,
    x: np.ndarray,
    jerk: np.ndarray,
    push_acc: np.ndarray,
    feet: np.ndarray,
    stance: np.ndarray,
    params: Params,
) -> Violation | None:
    """Executed ZMP over [t, t + Δt] against the support of the legs ``stance`` (those standing
    over the whole interval) at ``feet``."""
    if not np.all(np.isfinite(jerk)) or not np.all(np.isfinite(push_acc)):
        return Violation(t, "the planned jerk or the push is not finite", "state")
    s, z = zmp_interval(x, jerk, push_acc, params)
    m = signed_distance(z, support_hull(feet, stance, params))
    out = np.flatnonzero(m < -ZMP_TOLERANCE)
    if len(out) == 0:
        return None
    i = int(out[0])
    return Violation(
        float(t + s[i]),
        f"the ZMP left {_where(params)} between knots by {-float(m.min()) * 1e3:.1f} mm",
        "zmp",
    )


def first_violation(traj, params: Params) -> Violation | None:
    """First violation over a written trajectory (an ``ExecutedTrajectory``), or None.

    The interval support is the stance of the interval's first knot (the file holds no event
    times): the runner's test where gait events lie on the knot grid; where a lift-off falls
    inside an interval the runner, which has the plan's ``interval_stance``, is stricter.
    """
    for k in range(len(traj.t)):
        x = np.concatenate([traj.com[k], traj.com_vel[k], traj.com_acc[k]])
        t = float(traj.t[k])
        bad = check_knot(t, x, traj.feet[k], traj.stance[k], params) or check_interval(
            t, x, traj.jerk[k], traj.push_acc[k], traj.feet[k], traj.stance[k], params
        )
        if bad:
            return bad
    return None


def point_excursion(traj, params: Params) -> float:
    """Largest distance (m, ≥ 0) of the executed ZMP outside the wheels' polygon, at the
    knots and between them (the figure of ``support="report"`` walks)."""
    worst = 0.0
    for k in range(len(traj.t)):
        x = np.concatenate([traj.com[k], traj.com_vel[k], traj.com_acc[k]])
        _, z = zmp_interval(x, traj.jerk[k], traj.push_acc[k], params)
        hull = support_hull(traj.feet[k], traj.stance[k], params, wheels=True)
        worst = max(worst, -float(signed_distance(z, hull).min()))
    return worst

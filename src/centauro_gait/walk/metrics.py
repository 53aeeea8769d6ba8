"""Figures of an executed walk: tracking per segment and ZMP support margins.

Margins are computed with shapely from the stance feet alone (not from the QP rows):
positive inside, negative outside (distance to the boundary, m).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import box

from ..scenario import Scenario
from .safety import point_excursion


def signed_margin(point: np.ndarray, polygon: shapely.Geometry) -> float:
    """Distance from ``point`` to the boundary of ``polygon``: > 0 inside, < 0 outside."""
    return float(signed_margins(np.reshape(point, (1, 2)), np.array([polygon]))[0])


def signed_margins(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """:func:`signed_margin` of each ``points[k]`` (K, 2) in ``polygons[k]`` (K,) at once: the
    distance to the exterior ring of a polygon, to the geometry itself for a segment or a
    point (a hull of fewer than 3 points), negative where the polygon does not cover the point
    (shapely's array functions, without a Python object per point)."""
    pts = shapely.points(np.asarray(points, dtype=float))
    is_poly = shapely.get_type_id(polygons) == shapely.GeometryType.POLYGON
    boundary = np.where(is_poly, shapely.get_exterior_ring(polygons), polygons)
    d = shapely.distance(boundary, pts)
    return np.where(shapely.covers(polygons, pts), d, -d)


def point_polygons(points: np.ndarray, index: np.ndarray) -> np.ndarray:
    """:func:`point_polygon` of each group of ``points`` (n, 2) with the same ``index`` (n,)
    (sorted, 0..K-1): (K,) convex hulls."""
    return shapely.convex_hull(shapely.multipoints(np.asarray(points, dtype=float), indices=index))


def square_hull(feet: np.ndarray, delta_p: tuple[float, float]) -> shapely.Geometry:
    """Convex hull of the δp-squares around ``feet`` (n, 2)."""
    hx, hy = 0.5 * delta_p[0], 0.5 * delta_p[1]
    squares = [box(x - hx, y - hy, x + hx, y + hy) for x, y in feet]
    return shapely.union_all(squares).convex_hull


def point_polygon(feet: np.ndarray) -> shapely.Geometry:
    """Convex hull of the contact points ``feet`` (n, 2)."""
    return point_polygons(feet, np.zeros(len(feet), dtype=int))[0]


def zmp_margins(
    zmp: np.ndarray, feet: np.ndarray, stance: np.ndarray, delta_p: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(δp-square-hull margin, point-polygon margin) per knot (K,)."""
    m_sq = np.empty(len(zmp))
    m_pt = np.empty(len(zmp))
    for k in range(len(zmp)):
        f = feet[k][stance[k]]
        m_sq[k] = signed_margin(zmp[k], square_hull(f, delta_p))
        m_pt[k] = signed_margin(zmp[k], point_polygon(f))
    return m_sq, m_pt


def heading_frame(vectors: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(K, 2) world vectors in the heading frame of ``yaw`` (K,): R(ψ_k)ᵀ v_k."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack(
        [c * vectors[:, 0] + s * vectors[:, 1], -s * vectors[:, 0] + c * vectors[:, 1]], 1
    )


def segment_tracking(
    t: np.ndarray,
    com_vel: np.ndarray,
    scenario: Scenario,
    v_ref: np.ndarray | None = None,
    yaw: np.ndarray | None = None,
) -> list[dict]:
    """Mean CoM velocity over the second half of each constant-command segment.

    The error is against the reference the MPC planned with: ``v_ref`` (K, 2), the stored
    (clipped) reference over the same knots (its mean if it varied); without it (a walk not
    planned by the MPC) the segment's command. ``cmd`` is the segment's command as given (m/s).
    With the planned heading ``yaw`` (K,) (rad) velocities are compared in the heading frame,
    R(ψ_k)ᵀ ċ_k against R(ψ_k)ᵀ v_ref_k (the frame of the command: at ψ = 0 the world frame),
    and the mean yaw rate (finite differences of ``yaw``) is given beside the command's wz.
    A path scenario has no constant-command segments: no entry.
    """
    if scenario.waypoints:
        return []
    out = []
    for seg, (start, end, cmd) in zip(scenario.segments, scenario.segment_bounds(), strict=True):
        mid = 0.5 * (start + end)
        sel = (t >= mid) & (t < end)
        if not np.any(sel):
            continue
        vel, ref = com_vel[sel], None if v_ref is None else np.asarray(v_ref, dtype=float)[sel]
        if yaw is not None and np.any(yaw[sel] != 0.0):
            vel = heading_frame(vel, yaw[sel])
            ref = None if ref is None else heading_frame(ref, yaw[sel])
        v = cmd if ref is None else _reference(ref)
        mean = vel.mean(axis=0)
        rate = _yaw_rate(t[sel], None if yaw is None else yaw[sel])
        speed = float(np.linalg.norm(v))
        err = float(np.linalg.norm(mean - v))
        out.append(
            {
                "start": start,
                "end": end,
                "cmd": cmd.tolist(),
                "v_ref": v.tolist(),
                "v_mean": mean.tolist(),
                "abs_error": err,
                "rel_error": err / speed if speed > 0 else None,
                "along_ratio": float(mean @ v / speed**2) if speed > 0 else None,
                "wz": float(seg.wz),
                "wz_mean": rate,
            }
        )
    return out


def _yaw_rate(t: np.ndarray, yaw: np.ndarray | None) -> float | None:
    """Mean yaw rate (rad/s) over knots ``t`` (None without a heading or with one knot)."""
    if yaw is None or len(t) < 2:
        return None if yaw is None else 0.0
    return float((yaw[-1] - yaw[0]) / (t[-1] - t[0]))


def _reference(rows: np.ndarray) -> np.ndarray:
    """The (constant) reference of ``rows`` (n, 2); their mean if it varied."""
    return rows[0] if np.all(rows == rows[0]) else rows.mean(axis=0)


def walk_figures(traj) -> dict:
    """Summary figures of a :class:`~centauro_gait.walk.runner.Trajectory`. The ZMP margins
    are those of the plan's model: the cart-table ZMP, plus the swinging legs' shift
    ``zmp_shift`` when the walk has one (``zmp_model="swing_legs"``)."""
    p = traj.params
    zmp = traj.zmp if traj.zmp_shift is None else traj.zmp + traj.zmp_shift
    m_sq, m_pt = zmp_margins(zmp, traj.feet, traj.stance, p.delta_p)
    mt = np.asarray(traj.mpc_time)
    return {
        "tracking": segment_tracking(traj.t, traj.com_vel, traj.scenario, traj.v_ref, traj.yaw),
        "min_zmp_margin_square_hull": float(m_sq.min()),
        "min_zmp_margin_point_polygon": float(m_pt.min()),
        "max_zmp_outside_point_polygon": float(max(0.0, -m_pt.min())),
        "knots_outside_point_polygon": int((m_pt < 0).sum()),
        # knots and between knots (the executed cubic): by design > 0 only for support="report"
        "max_zmp_outside_point_polygon_continuous": point_excursion(traj, p),
        "knots": int(len(traj.t)),
        "min_stance_feet": int(traj.stance.sum(axis=1).min()),
        "mpc_time_median_ms": float(np.median(mt) * 1e3),
        "mpc_time_p99_ms": float(np.percentile(mt, 99) * 1e3),
        "mpc_time_max_ms": float(mt.max() * 1e3),
        "recovered_knots": int(np.sum(traj.recovered)) if traj.recovered is not None else 0,
    }

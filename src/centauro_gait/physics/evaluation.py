"""Figures of a simulation: slip and sliding of the wheels, CoM error, centre of pressure and
its margin in the support polygon, contact mismatch (:func:`sim_figures`)."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ..legs import LEG_NAMES
from ..planning.params import GRAVITY
from ..runs.sim import SimFile
from .loop import SimResult, tilt_angle, tilt_error
from .motion import stance_runs


def wheel_slip(result: SimResult) -> np.ndarray:
    """(4,) largest horizontal displacement (m) of each wheel's ground point ``contact_i``
    within any planned stance run, measured from ``slip_grace`` s after the touchdown (for the
    run that starts the file: after the initial placement on the floor at t0)."""
    dt = result.plan.dt
    grace = int(round(result.params.slip_grace / dt))
    stance = result.plan.stance[: result.n]
    slip = np.zeros(4)
    for j, a, b in stance_runs(stance):
        a0 = a + grace
        if a0 >= b:
            continue
        xy = result.wheel_pos[a0:b, j, :2]
        slip[j] = max(slip[j], float(np.linalg.norm(xy - xy[0], axis=1).max()))
    return slip


def wheel_sliding(result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """(net, path) per wheel (4,) (m): sliding of the wheel on the floor during planned stance.

    With u_j the horizontal velocity of wheel j's material point at its contact
    (``slide_vel``; 0 while the wheel is off the floor), over each planned stance run from
    ``slip_grace`` s after the touchdown: net = max_t ‖Σ_{a0≤i<t} u_j,i δt‖ (the largest
    displacement produced by sliding), path = Σ ‖u_j,i‖ δt; the largest over the runs.
    Unlike :func:`wheel_slip` it is 0 for a wheel that rolls, steers or cambers without
    sliding (which moves the ankle-fixed point ``contact_i`` by up to r·δφ and w/2·δψ).
    """
    dt = result.plan.dt
    grace = int(round(result.params.slip_grace / dt))
    net = np.zeros(4)
    path = np.zeros(4)
    for j, a, b in stance_runs(result.plan.stance[: result.n]):
        a0 = a + grace
        if a0 >= b:
            continue
        u = result.slide_vel[a0:b, j, :2] * dt
        net[j] = max(net[j], float(np.linalg.norm(np.cumsum(u, axis=0), axis=1).max()))
        path[j] = max(path[j], float(np.linalg.norm(u, axis=1).sum()))
    return net, path


def centre_of_pressure(result: SimResult) -> np.ndarray:
    """(N, 2) centre of pressure Σ f_z,j p_j / Σ f_z,j of the measured wheel forces (NaN when
    nothing touches)."""
    fz = np.clip(result.contact_forces[:, :, 2], 0.0, None)
    p = np.nan_to_num(result.contact_pos[:, :, :2])
    tot = fz.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = (fz[:, :, None] * p).sum(axis=1) / tot[:, None]
    cop[tot <= 0] = np.nan
    return cop


def cop_margins(result: SimResult, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(sample indices, signed margins (m)) of the CoP in the convex hull of the wheels in
    contact (positive inside; with < 3 wheels the hull is a segment or a point, margin ≤ 0;
    NaN where no wheel touches)."""
    from ..walk.metrics import point_polygons, signed_margins

    idx = np.arange(0, result.n, max(1, int(stride)))
    cop = centre_of_pressure(result)[idx]
    out = np.full(len(idx), np.nan)
    on = result.contact[idx]
    ok = on.any(axis=1) & np.all(np.isfinite(cop), axis=1)
    if ok.any():
        sample, wheel = np.nonzero(on[ok])  # row-major: each sample's wheels in leg order
        hulls = point_polygons(result.contact_pos[idx[ok]][sample, wheel, :2], sample)
        out[ok] = signed_margins(cop[ok], hulls)
    return idx, out


def sim_figures(result: SimResult, cop_stride: int = 1) -> dict:
    """Figures of a simulation (JSON-serialisable): fall, slip, CoM error, CoP margin."""
    p = result.params
    n = result.n
    plan = result.plan
    com_err = np.linalg.norm(result.com - plan.com_ref[:n], axis=1)
    com_err_xy = np.linalg.norm(result.com[:, :2] - plan.com_ref[:n, :2], axis=1)
    tilt = tilt_angle(result.base_quat)
    tilt_err = tilt_error(result.base_quat, plan.q[:n, 3:7])
    slip = wheel_slip(result)
    idx, marg = cop_margins(result, cop_stride)
    on = np.isfinite(marg)
    fz = result.contact_forces[:, :, 2]
    planned_on = plan.stance[:n]
    return {
        "duration_planned": float(plan.t[-1] - plan.t[0]),
        "duration_simulated": float(result.t[-1] - result.t[0]) if n else 0.0,
        "falls": result.fall is not None,
        "fall": result.fall,
        "mass_mujoco": result.mass,
        "base_height_min": float(result.base_pos[:, 2].min()),
        "base_height_max": float(result.base_pos[:, 2].max()),
        "base_height_error_max": float(np.abs(result.base_pos[:, 2] - plan.q[:n, 2]).max()),
        "tilt_max_deg": float(np.degrees(tilt.max())),
        "tilt_plan_max_deg": float(np.degrees(tilt_angle(plan.q[:n, 3:7]).max())),
        "tilt_error_max_deg": float(np.degrees(tilt_err.max())),
        "bounds": {
            "max_tilt_error_deg": float(np.degrees(p.max_tilt)),
            "max_height_error": p.max_height_error,
        },
        "slip_per_wheel": {name: float(s) for name, s in zip(LEG_NAMES, slip, strict=True)},
        "slip_max": float(slip.max()),
        **_sliding_figures(result),
        "com_err_max": float(com_err.max()),
        "com_err_rms": float(np.sqrt(np.mean(com_err**2))),
        "com_err_xy_max": float(com_err_xy.max()),
        "com_err_final": float(com_err[-1]),
        "cop_margin_min": float(np.nanmin(marg)) if on.any() else None,
        "cop_margin_p1": float(np.percentile(marg[on], 1)) if on.any() else None,
        "cop_on_edge_fraction": float(np.mean(marg[on] < 1e-3)) if on.any() else None,
        "contact_mismatch_fraction": float(np.mean(result.contact != planned_on)),
        "unplanned_contact_fraction": float(np.mean(result.contact & ~planned_on)),
        "lost_contact_fraction": float(np.mean(~result.contact & planned_on)),
        "normal_force_max": float(fz.max()),
        "other_body_contact": bool(result.other_contact.any()),
        "torque_max": float(np.abs(result.tau).max()),
        "ff_residual_max": float(result.ff.residual[:n].max()) if result.ff is not None else None,
        "ff_unmatched_fraction": (
            float(np.mean(result.ff.residual[:n] > 0.01 * result.mass * GRAVITY))
            if result.ff is not None
            else None
        ),
        "params": asdict(p),
    }


def _sliding_figures(result: SimResult) -> dict:
    net, path = wheel_sliding(result)
    return {
        "sliding_per_wheel": {k: float(s) for k, s in zip(LEG_NAMES, net, strict=True)},
        "sliding_max": float(net.max()),
        "sliding_path_per_wheel": {k: float(s) for k, s in zip(LEG_NAMES, path, strict=True)},
    }


def planned_forces(result: SimResult) -> np.ndarray | None:
    """(N, 4, 3) wheel forces (N) the controller planned: the pd feed-forward distribution or
    the wbid QP's; None for the pd controller without feed-forward."""
    if result.ff is not None:
        return result.ff.forces[: result.n]
    return result.controller_forces


def sim_file(result: SimResult) -> SimFile:
    """The content of ``sim.npz`` for ``result`` (:mod:`centauro_gait.runs.sim`)."""
    return SimFile(
        t=result.t,
        base_pos=result.base_pos,
        base_quat=result.base_quat,
        com=result.com,
        contact_forces=result.contact_forces,
        contact=result.contact,
        q=result.q,
        contact_pos=result.contact_pos,
        wheel_pos=result.wheel_pos,
        tau=result.tau,
        cop=centre_of_pressure(result),
        com_ref=result.plan.com_ref[: result.n],
        planned_forces=planned_forces(result),
        slide_vel=result.slide_vel,
    )

"""The ZMP shift of the swinging legs, which the cart-table model (D2.6 eq. 3) ignores.

The whole-body ZMP of a robot of mass M whose CoM c stays at height h (c̈_z = 0, what the IK
realises) is

    z = c_xy − h c̈_xy / g + (−L̇_y, L̇_x) / (M g),

L the centroidal angular momentum; the cart-table model of the MPC keeps the first two terms
(L̇ = 0). While a leg swings, its foot p(t) moves on a known profile (the swing of
:mod:`centauro_gait.wholebody.online`: a rest-to-rest quintic from the lift-off point to the
landing point in xy, the bump 64 H s³ (1 − s)³ in z, s the swing phase) and the angular
momentum of the leg about the CoM gives, with the leg lumped into two effective masses
(``zmp_model="swing_legs"``, :class:`~centauro_gait.planning.params.Params`):

    d = [ m_xy a_xy + m_z (p_xy − c_xy) a_z ] / (M g),                                  (S)

a_xy, a_z the foot's acceleration, m_xy (kg·m, ``swing_leg_moment``) the moment of the mass
that follows the foot horizontally about the CoM height, m_z (kg, ``swing_leg_mass``) the mass
that follows it vertically, M = ``mass``. The real ZMP is z + d; the QP keeps z + d inside the
polygon (12) by moving the bounds of its rows by −N d (:mod:`.qp.point_polygon`): d is data
(the swing's timing from the gait phase, the lift-off point, the landing point one stride of
the reference velocity ahead, the CoM where the reference velocity takes it), so the QP stays
a QP of the same structure. Measured (benchmarks/zmp_model_error.py,
docs/data/zmp_model_error.json): in closed loop the whole-body ZMP of the IK's motion is about
2 cm (median) off the cart-table ZMP while a leg swings, up to 5-6 cm, largest at lift-off and
touchdown, where a_z pulls the ZMP toward the swinging leg, across the edge of the stance
triangle.
"""

from __future__ import annotations

import numpy as np

from .params import Params
from .phase import GaitPhase


def swing_foot_acceleration(
    s: np.ndarray, T: float, stride: np.ndarray, height: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position fraction σ (n,), horizontal acceleration (n, 2), vertical acceleration (n,))
    of a swing of duration T (s) over ``stride`` (2,) (m) with apex ``height`` (m) at phases s:
    σ = 10 s³ − 15 s⁴ + 6 s⁵ (rest-to-rest quintic), z = 64 H s³ (1 − s)³."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    sigma = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    a_xy = np.outer((60.0 * s - 180.0 * s**2 + 120.0 * s**3) / T**2, stride)
    a_z = height * 384.0 * s * (1.0 - s) * (5.0 * s * s - 5.0 * s + 1.0) / T**2
    return sigma, a_xy, a_z


def swing_zmp_shift(
    params: Params,
    t: np.ndarray,
    swings,
    lift_off: np.ndarray,
    landing: np.ndarray,
    com: np.ndarray,
) -> np.ndarray:
    """(n, 2) ZMP shift d (S) (m) at times ``t`` (n,) of the swings ``swings`` (``leg``,
    ``lift_off``, ``touchdown`` (s)), leg j's foot moving from ``lift_off[j]`` to
    ``landing[j]`` ((4, 2) m), the CoM at ``com`` (n, 2) (m)."""
    t = np.asarray(t, dtype=float)
    d = np.zeros((len(t), 2))
    k = 1.0 / (params.mass * params.g)
    for sw in swings:
        T = sw.touchdown - sw.lift_off
        on = (t > sw.lift_off) & (t < sw.touchdown)
        if T <= 0 or not on.any():
            continue
        j = sw.leg
        stride = landing[j] - lift_off[j]
        sigma, a_xy, a_z = swing_foot_acceleration(
            (t[on] - sw.lift_off) / T, T, stride, params.swing_height
        )
        p = lift_off[j] + np.outer(sigma, stride)
        d[on] += k * (params.swing_leg_moment * a_xy)
        d[on] += k * params.swing_leg_mass * (p - com[on]) * a_z[:, None]
    return d


def point_times(params: Params, phase: GaitPhase) -> np.ndarray:
    """(M, 4) times (s) of the points of the polygon rows (12): knot k = 1..M and the Bézier
    points P1, P2, P3 of [t_k-1, t_k] (at t_k-1 + q Δt / 3)."""
    t = np.asarray(phase.times, dtype=float)
    out = np.empty((params.M, 4))
    out[:, 0] = t[1:]
    for q in range(1, 4):
        out[:, q] = t[:-1] + q * params.dt / 3.0
    return out


def polygon_shift(
    params: Params, phase: GaitPhase, x0: np.ndarray, v_ref: np.ndarray, feet: np.ndarray
) -> np.ndarray | None:
    """(M, 4, 2) shift d (S) at the points of the polygon rows (12) (:func:`point_times`), or
    None for ``zmp_model="cart_table"``. Data only: a leg swings from its current foothold
    ``feet`` (its lift-off point) to one stride ahead, v_ref·T (T = 4 × the phase's nominal
    slot); the CoM moves from x0 at v_ref."""
    if params.zmp_model == "cart_table":
        return None
    times = point_times(params, phase).reshape(-1)
    return predicted_shift(params, phase, times, x0, v_ref, feet).reshape(params.M, 4, 2)


def knot_shift(
    params: Params, phase: GaitPhase, x0: np.ndarray, v_ref: np.ndarray, feet: np.ndarray
) -> np.ndarray | None:
    """(2,) shift d (S) at knot 0 (the phase's first time, the measured state's), the same
    prediction as :func:`polygon_shift`; None for ``zmp_model="cart_table"``. The model's ZMP
    of the state is its cart-table ZMP + d (``trajectory.npz`` ``zmp_shift``)."""
    if params.zmp_model == "cart_table":
        return None
    t0 = np.array([float(phase.times[0])])
    return predicted_shift(params, phase, t0, x0, v_ref, feet)[0]


def predicted_shift(
    params: Params,
    phase: GaitPhase,
    times: np.ndarray,
    x0: np.ndarray,
    v_ref: np.ndarray,
    feet: np.ndarray,
) -> np.ndarray:
    """(n, 2) shift d (S) at ``times`` (n,) (s) of the phase's swings, each from its foothold
    ``feet`` (4, 2) (m) to one stride v_ref·T ahead, the CoM moving from x0 (m) at v_ref (m/s)."""
    v_ref = np.asarray(v_ref, dtype=float)[:2]
    feet = np.asarray(feet, dtype=float)
    landing = feet + v_ref * (4.0 * phase.slot_time)
    t0 = float(phase.times[0])
    com = np.asarray(x0, dtype=float)[:2] + np.outer(times - t0, v_ref)
    return swing_zmp_shift(params, times, phase.swings, feet, landing, com)

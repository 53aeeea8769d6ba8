"""A scripted crawl: a closed-form executed trajectory, not planned, for IK tests and benchmarks.

The CoM starts at rest at ``com0``, reaches the forward velocity v with a jerk
bang-bang ramp (jerk +J for ``n_ramp`` knots, then -J, so the ramp velocity gain is
J (n_ramp Δt)² = v), then moves at constant velocity. An optional lateral sway
c_y(t) = Y (1 - cos ωt) of period 4·slot is added (its jerk -Y ω³ sin ωt averaged over
each interval; the initial lateral acceleration is Y ω²). The state is propagated exactly
(same formula as :func:`centauro_gait.wholebody.references.com_reference`). The gait is a crawl:
one leg swings at a time, ``swing`` seconds every ``slot`` seconds, order RL, FL, RR, FR
(indices 3, 0, 2, 1); a landing point is the nominal offset around the CoM expected at mid-stance.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..planning.params import Params
from ..runs.trajectory import ExecutedTrajectory

CRAWL_ORDER = (3, 0, 2, 1)


def scripted_crawl(
    duration: float = 4.0,
    v: tuple[float, float] = (0.1, 0.0),
    params: Params | None = None,
    com0: tuple[float, float] = (0.0, 0.0),
    swing: float = 0.6,
    slot: float = 0.75,
    first_liftoff: float = 0.5,
    ramp_time: float = 0.5,
    sway: float = 0.0,
    push: tuple[float, float, float, float] | None = None,
) -> ExecutedTrajectory:
    """Executed trajectory of ``duration`` seconds at knot spacing ``params.dt``.

    Only what the motion defines is filled: the MPC's keys (``v_ref``, ``mpc_time``,
    ``footholds``, ``recovered``, ``slack``) are None; ``zmp`` is the cart-table ZMP
    c - c̈/ω².

    Args:
        duration: Length (s).
        v: Cruise CoM velocity (m/s).
        params: Planner parameters (dt and nominal stance); defaults to ``Params()``.
        com0: Initial planar CoM.
        swing: Swing duration of the crawl gait (s).
        slot: Slot period of the crawl gait (s).
        first_liftoff: Time of the first lift-off (s).
        ramp_time: Duration of each half of the jerk ramp (s).
        sway: Amplitude Y (m) of a lateral CoM sway of period 4·slot (0 = none).
        push: Optional (t_start, t_stop, ax, ay): constant ``push_acc`` over that window.
    """
    p = params if params is not None else Params()
    if duration <= 0:
        raise ParameterError(f"duration must be > 0 s, got {duration!r}")
    if not 0 < swing < slot:
        raise ParameterError(f"swing must be in (0, slot={slot}) s, got {swing!r}")
    dt = p.dt
    K = int(round(duration / dt))
    t = np.arange(K) * dt
    v = np.asarray(v, dtype=float)
    n_ramp = max(1, int(round(ramp_time / dt)))
    J = v / (n_ramp * dt) ** 2
    jerk = np.zeros((K, 2))
    jerk[:n_ramp] = J
    jerk[n_ramp : 2 * n_ramp] = -J
    w = 2 * np.pi / (4 * slot)
    if sway:
        # interval average of -Y ω³ sin(ωt): exact for the integral of the jerk
        jerk[:, 1] += sway * w**2 * (np.cos(w * (t + dt)) - np.cos(w * t)) / dt
    push_acc = np.zeros((K, 2))
    if push is not None:
        t_a, t_b, ax, ay = push
        push_acc[(t >= t_a) & (t < t_b)] = (ax, ay)
    com = np.zeros((K, 2))
    vel = np.zeros((K, 2))
    acc = np.zeros((K, 2))
    com[0] = com0
    acc[0, 1] = sway * w**2
    for k in range(K - 1):
        a = acc[k] + push_acc[k]
        com[k + 1] = com[k] + vel[k] * dt + a * dt**2 / 2 + jerk[k] * dt**3 / 6
        vel[k + 1] = vel[k] + a * dt + jerk[k] * dt**2 / 2
        acc[k + 1] = acc[k] + jerk[k] * dt

    offsets = p.nominal_offsets
    stance = np.ones((K, 4), dtype=bool)
    feet = np.repeat((np.asarray(com0) + offsets)[None], K, axis=0)
    mid_stance = (4 * slot - swing) / 2
    n = 0
    while True:
        t0 = first_liftoff + n * slot
        if t0 >= t[-1]:
            break
        leg = CRAWL_ORDER[n % 4]
        t1 = t0 + swing
        k0 = int(np.searchsorted(t, t0 - 1e-9))
        k1 = int(np.searchsorted(t, t1 - 1e-9))
        p0 = feet[max(k0 - 1, 0), leg].copy()
        i_td = min(k1, K - 1)
        p1 = com[i_td] + vel[i_td] * mid_stance + offsets[leg]
        p1 = np.where(np.abs(v) > 0, p1, p0)  # no step along an axis without motion
        stance[k0:k1, leg] = False
        s = (t[k0:k1] - t0) / swing
        feet[k0:k1, leg] = p0 + np.outer(s, p1 - p0)
        feet[k1:, leg] = p1
        n += 1
    return ExecutedTrajectory(
        t=t,
        com=com,
        com_vel=vel,
        com_acc=acc,
        zmp=com - acc / p.omega**2,
        jerk=jerk,
        push_acc=push_acc,
        feet=feet,
        stance=stance,
        dt=dt,
    )

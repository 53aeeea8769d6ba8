"""Gait instants of a walk, read from its stance flags: where to push it.

The report's push test (D2.6 Fig 4) pushes the robot at chosen phases of the crawl. Instead of
hard-coding times (which move with the stride T, the duty cycle β and the start of the walking
segment), :func:`gait_instants` reads them from the stance flags of the undisturbed walk (the
1 kHz flags of ``joints.npz``, or the knots of ``trajectory.npz``):

- ``"four-stance"``: 0.1 s before the first lift-off after ``after`` (all four legs down; the
  four-stance phase between a touchdown and the next lift-off lasts (β − 3/4)·T, 0.15 s with
  Table 1);
- ``"lift-off"``: 0.05 s after that lift-off (three legs down, the swing just begun);
- ``"mid-swing"``: the middle of that swing (lift-off and its touchdown).
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np

from ..exceptions import ParameterError

Instant = Literal["four-stance", "lift-off", "mid-swing"]
#: The named gait instants, in the order of a gait cycle.
INSTANTS: tuple[str, ...] = get_args(Instant)
#: Offsets (s) of the four-stance and lift-off instants from the lift-off they are read from.
BEFORE_LIFT_OFF = 0.1
AFTER_LIFT_OFF = 0.05


def gait_instants(t: np.ndarray, stance: np.ndarray, after: float) -> dict[str, float]:
    """The times (s) of :data:`INSTANTS` at the first lift-off after ``after`` (s).

    Args:
        t: Sample times (s), increasing, shape (n,).
        stance: Stance flags, shape (n, 4) (True: the leg stands).
        after: The instants are those of the first lift-off at t > ``after``.

    Raises:
        ParameterError: no lift-off after ``after``, or that swing does not end in the samples.
    """
    t = np.asarray(t, dtype=float)
    st = np.asarray(stance).astype(bool)
    if st.ndim != 2 or st.shape != (len(t), 4):
        raise ParameterError(f"stance must have shape ({len(t)}, 4), got {st.shape}")
    lifts = [np.flatnonzero(st[:-1, j] & ~st[1:, j]) + 1 for j in range(4)]
    first = [(t[k[t[k] > after][0]], j) for j, k in enumerate(lifts) if np.any(t[k] > after)]
    if not first:
        raise ParameterError(
            f"no lift-off after {after:g} s in the walk (it ends at {t[-1]:g} s): gait instants "
            "need a walk that steps after that time"
        )
    t_lo, j = min(first)
    i_lo = int(np.searchsorted(t, t_lo))
    down = np.flatnonzero(st[i_lo:, j])
    if down.size == 0:
        raise ParameterError(
            f"the swing of leg {j} lifted off at {t_lo:g} s does not end before the walk's end "
            f"({t[-1]:g} s): walk longer to read the mid-swing instant"
        )
    t_td = t[i_lo + int(down[0])]
    return {
        "four-stance": float(t_lo - BEFORE_LIFT_OFF),
        "lift-off": float(t_lo + AFTER_LIFT_OFF),
        "mid-swing": float(0.5 * (t_lo + t_td)),
    }

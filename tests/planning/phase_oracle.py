"""An independent, loop-based builder of the gait phase: the test oracle of ``build_phase``.

This is the straightforward implementation the library had before its builder was vectorised
(:func:`centauro_gait.planning.phase.phase_from_slots`); the tests compare the two field by field.
It is not library code: one builder lives in the package.
"""

from __future__ import annotations

import numpy as np

from centauro_gait.legs import PARTITIONS
from centauro_gait.planning.gait import _EPS, CrawlGait, Swing
from centauro_gait.planning.phase import GaitPhase, designation_weights, footspan_combos


def _stance_and_index(
    leg_swings: list[Swing], t0: float, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    stance = np.ones(times.shape, dtype=bool)
    index = np.zeros(times.shape, dtype=int)
    for s in leg_swings:
        stance &= ~((times >= s.lift_off - _EPS) & (times < s.touchdown - _EPS))
        if s.touchdown > t0 + _EPS:
            index += times >= s.touchdown - _EPS
    return stance, index


def oracle_phase(
    gait: CrawlGait, t0: float, v_ref: np.ndarray, partition: str | None = None
) -> GaitPhase:
    """Gait phase over the horizon starting at ``t0`` (gait must be updated to ``t0``).

    ``partition`` is the concrete partition to use (default: the parameters', front-back
    for ``"adaptive"``).
    """
    p = gait.params
    if partition is None:
        partition = "front-back" if p.partition == "adaptive" else p.partition
    pairs = PARTITIONS[partition]
    M, M_P = p.M, p.M_P
    times = t0 + p.dt * np.arange(M + 1)
    t_look = t0 + p.horizon + 2 * p.T
    s0, vals, swings = gait.swings(t0, v_ref, t_look)

    stance = np.ones((M + 1, 4), dtype=bool)
    foothold = np.zeros((M + 1, 4), dtype=int)
    touchdown = np.full((4, M_P), np.nan)
    mid = np.full((4, M_P + 1), np.nan)
    per_leg = [[s for s in swings if s.leg == j] for j in range(4)]
    for j in range(4):
        stance[:, j], foothold[:, j] = _stance_and_index(per_leg[j], t0, times)
        future = [s for s in per_leg[j] if s.touchdown > t0 + _EPS]
        past = [s for s in per_leg[j] if s.touchdown <= t0 + _EPS]
        for i, s in enumerate(future[:M_P]):
            touchdown[j, i] = s.touchdown
        # mid-stance of foothold i: between its touchdown and the next lift-off
        starts = [past[-1].touchdown if past else np.nan] + [s.touchdown for s in future]
        ends = [s.lift_off for s in future]
        for i in range(M_P + 1):
            if i < len(starts) and np.isfinite(starts[i]):
                end = ends[i] if i < len(ends) else starts[i] + p.beta * p.T
                mid[j, i] = 0.5 * (starts[i] + end)
    if int(foothold.max()) > M_P:
        raise RuntimeError("internal: more touchdowns in the horizon than M_P (validation gap)")

    weight = designation_weights(times, pairs, s0, vals, stance, p)

    # foothold combinations standing at the same time (now or later within the lookahead)
    bounds = sorted({t0, t_look} | {s.lift_off for s in swings} | {s.touchdown for s in swings})
    probe = np.array(
        [0.5 * (x + y) for x, y in zip(bounds[:-1], bounds[1:], strict=True) if y > t0 + _EPS]
        + list(times)
    )
    st_idx = [_stance_and_index(per_leg[j], t0, probe) for j in range(4)]
    combos = footspan_combos(
        np.stack([st for st, _ in st_idx], axis=1), np.stack([ix for _, ix in st_idx], axis=1), M_P
    )
    return GaitPhase(
        t0=t0,
        times=times,
        stance=stance,
        foothold=foothold,
        weight=weight,
        touchdown=touchdown,
        mid_stance=mid,
        footspan_combos=combos,
        swings=swings,
        walking=np.array([vals[gait.slot_of(t) - s0] >= 0 for t in times]),
        interval_stance=np.array(
            [
                [
                    not any(s.lift_off < b - _EPS and s.touchdown > a + _EPS for s in per_leg[j])
                    for j in range(4)
                ]
                for a, b in zip(times[:-1], times[1:], strict=True)
            ]
        ),
        slot0=s0,
        slot_values=tuple(vals),
        slot_time=p.slot_time,
        partition=partition,
    )

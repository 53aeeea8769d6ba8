"""Memory and time budget of a walk, estimated before any work (provisional constants).

:func:`estimate` gives the knots, the estimated peak memory (MiB) and wall time (s) of a walk;
:func:`check_budget` refuses a walk beyond :data:`MAX_MEMORY_MIB` or :data:`MAX_TIME_S` unless
forced. The constants are being measured (see the module's ``__main__``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..exceptions import ParameterError
from ..planning.params import Params
from ..scenario import Scenario

#: Largest estimated peak memory (MiB) accepted without ``force``.
MAX_MEMORY_MIB = 2048.0
#: Largest estimated wall time (s) accepted without ``force``.
MAX_TIME_S = 3600.0

#: Provisional model constants (replaced by measured ones).
BASE_MIB = 150.0
KNOT_BYTES = 3000.0
STRUCTURES = 128
STRUCT_BYTES_PER_MN = 40.0
ITER_S = (2e-3, 1e-4, 2e-6)


@dataclass(frozen=True)
class Budget:
    """Estimated cost of a walk.

    Attributes:
        knots: MPC iterations round(duration / dt) (count).
        memory_mib: Estimated peak resident memory (MiB).
        time_s: Estimated wall time of the MPC loop (s).
    """

    knots: int
    memory_mib: float
    time_s: float


def estimate(scenario: Scenario, params: Params) -> Budget:
    """The :class:`Budget` of walking ``scenario`` with ``params`` (no planner is built)."""
    knots = int(round(scenario.duration / params.dt))
    n = params.n_variables
    struct = STRUCT_BYTES_PER_MN * params.M * n * min(STRUCTURES, max(knots, 1))
    mem = BASE_MIB + (knots * KNOT_BYTES + struct) / 2**20
    a, b, c = ITER_S
    t_iter = a + b * params.M + c * params.M**2
    return Budget(knots=knots, memory_mib=mem, time_s=knots * t_iter)


def check_budget(scenario: Scenario, params: Params, force: bool = False) -> Budget:
    """The :class:`Budget`; ParameterError beyond the limits unless ``force``."""
    b = estimate(scenario, params)
    if force:
        return b
    over = []
    if b.memory_mib > MAX_MEMORY_MIB:
        over.append(f"~{b.memory_mib:.0f} MiB of memory (limit {MAX_MEMORY_MIB:.0f} MiB)")
    if not math.isfinite(b.time_s) or b.time_s > MAX_TIME_S:
        over.append(f"~{b.time_s:.0f} s of computation (limit {MAX_TIME_S:.0f} s)")
    if over:
        raise ParameterError(
            f"duration = {scenario.duration} s with dt = {params.dt} s ({b.knots} knots), "
            f"M = {params.M}, M_P = {params.M_P} need {' and '.join(over)}; "
            "shorten the walk or the horizon, or pass --force"
        )
    return b

"""Memory and time budget of a walk, estimated before any work.

:func:`estimate` gives the knots, the estimated peak memory (MiB) and wall time (s) of a walk
with the default (cached, DAQP) MPC path; :func:`check_budget` refuses, with a
:class:`~centauro_gait.exceptions.ParameterError`, a walk estimated beyond
:data:`MAX_MEMORY_MIB` (2 GiB) or :data:`MAX_TIME_S` (1 h) unless forced. Neither builds a
planner: the estimate takes microseconds.

The model::

    memory = BASE_MIB + knots * KNOT_BYTES + structures * (STRUCT_MN * M * n_V + STRUCT_N * n_V)
    time   = knots * ITER_A * n_V**ITER_P + structures * BUILD_A * n_V**BUILD_P
    structures = min(knots, CACHE_SIZE) * (2 if partition == "adaptive" else 1)

with n_V = 4M + 12 + 8 M_P the QP's variables. ``KNOT_BYTES`` is what the runner keeps per
executed knot (its row lists, then the stacked arrays); a cached gait structure
(:class:`~centauro_gait.planning.solve.structure.Structure`: reduced rows C K of m_r ~ M rows
by n_V - 6 columns, cost maps) takes ``STRUCT_MN * M * n_V + STRUCT_N * n_V`` bytes, and the
structure cache keeps up to ``CACHE_SIZE`` of them per partition (a steady walk uses ~104; the
bound is the estimate). ``ITER_*`` is the MPC step on a cache hit, ``BUILD_*`` the extra cost
of building a structure (a cache miss). The reference path (``--naive``, other solvers) keeps
no structure cache and is slower per knot: the estimate bounds its memory, not its time.

The constants were measured on the project's 2-core machine (shared, so times are noisy to
some 30 %) by ``python -m centauro_gait.walk.budget --measure``: forward walks at 0.1 m/s with
M = 20 (M_P 2), 40 (2 and 5), 80 (3) and 120 (5), RSS from ``getrusage``, structure bytes
summed over the cache's arrays, times per step from ``perf_counter``. Measured per
structure: 0.63 MiB (M 20), 1.90 (M 40), 6.4 (M 80), 13.8 (M 120), 23.7 (M 160, n_V 700);
median step 0.43 ms (M 20), 6.0 ms (M 80), 24 ms (M 120), 100 ms (M 160: beyond the fit,
which gives 36 ms). Peak RSS measured / estimated with the probe's knots: 164 / 165 MiB (M 20,
1200 knots), 323 / 322 (M 40), 833 / 899 (M 80), 1663 / 1845 (M 120); the default 60 s walk
is estimated at 165 MiB and 0.8 s (the sum of median steps; the whole walk takes ~1.6 s,
the runner's own work and slower steps are not in the model).
"""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..exceptions import ParameterError
from ..planning.params import Params
from ..scenario import Scenario

#: Largest estimated peak memory (MiB) accepted without ``force``.
MAX_MEMORY_MIB = 2048.0
#: Largest estimated wall time (s) accepted without ``force``.
MAX_TIME_S = 3600.0

#: Resident memory (MiB) of the interpreter with the package and its solvers imported.
BASE_MIB = 73.0
#: Bytes kept per executed knot (runner rows and the stacked trajectory).
KNOT_BYTES = 5160.0
#: Bytes per structure: STRUCT_MN * M * n_V + STRUCT_N * n_V.
STRUCT_MN = 208.0
STRUCT_N = 2370.0
#: Structures kept per partition (``CachedQPSolver``'s default ``cache_size``).
CACHE_SIZE = 128
#: Step time on a cache hit (s): ITER_A * n_V ** ITER_P.
ITER_A, ITER_P = 1.53e-9, 2.59
#: Extra time of a cache miss (s): BUILD_A * n_V ** BUILD_P.
BUILD_A, BUILD_P = 2.69e-6, 1.54


@dataclass(frozen=True)
class Budget:
    """Estimated cost of a walk.

    Attributes:
        knots: MPC iterations round(duration / dt) (count).
        structures: Gait structures the cache may hold (count, upper bound).
        memory_mib: Estimated peak resident memory (MiB).
        time_s: Estimated wall time of the MPC loop (s).
    """

    knots: int
    structures: int
    memory_mib: float
    time_s: float

    def describe(self) -> str:
        """One line: knots, memory and time."""
        return (
            f"{self.knots} knots, ~{self.memory_mib:.0f} MiB of memory and "
            f"~{_duration(self.time_s)} of computation"
        )


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "unbounded time"
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.3g} h"


def estimate(scenario: Scenario, params: Params) -> Budget:
    """The :class:`Budget` of walking ``scenario`` with ``params`` (no planner is built)."""
    ratio = scenario.duration / params.dt
    knots = int(round(ratio)) if math.isfinite(ratio) and ratio < 1e15 else 10**15
    n = params.n_variables
    per_partition = min(knots, CACHE_SIZE)
    structures = per_partition * (2 if params.partition == "adaptive" else 1)
    struct_bytes = STRUCT_MN * params.M * n + STRUCT_N * n
    mem = BASE_MIB + (knots * KNOT_BYTES + structures * struct_bytes) / 2**20
    t = knots * ITER_A * n**ITER_P + structures * BUILD_A * n**BUILD_P
    return Budget(knots=knots, structures=structures, memory_mib=mem, time_s=t)


def check_budget(scenario: Scenario, params: Params, force: bool = False) -> Budget:
    """The :class:`Budget` of the walk; beyond the limits a ParameterError unless ``force``.

    Raises:
        ParameterError: one line naming the duration, dt, M and M_P, the estimate and the
            limits (:data:`MAX_MEMORY_MIB`, :data:`MAX_TIME_S`), and how to pass anyway.
    """
    b = estimate(scenario, params)
    over = []
    if b.memory_mib > MAX_MEMORY_MIB:
        over.append(f"memory > {MAX_MEMORY_MIB / 1024:.0f} GiB")
    if b.time_s > MAX_TIME_S:
        over.append(f"time > {MAX_TIME_S / 3600:.0f} h")
    if over and not force:
        raise ParameterError(
            f"walk too large ({' and '.join(over)}): duration = {scenario.duration:g} s at "
            f"dt = {params.dt:g} s, M = {params.M}, M_P = {params.M_P} need an estimated "
            f"{b.describe()}; shorten the duration or the horizon M, or pass --force"
        )
    return b


# ------------------------------------------------------------------ measurement
def _probe(M: int, M_P: int, duration: float) -> dict:
    """One forward walk with the cached MPC: RSS, structure bytes, hit and miss step times."""
    from ..planning.cart_table import discretize
    from ..planning.registry import make_planner
    from ..runs.trajectory import ROW_KEYS

    p = Params(M=M, M_P=M_P)
    mpc = make_planner("joint", p, "daqp")
    A, B = discretize(p.dt)
    x, v = np.zeros(6), np.array([0.1, 0.0])
    hit, miss = [], []
    rows: dict[str, list] = {k: [] for k in ROW_KEYS}
    for k in range(int(round(duration / p.dt))):
        solver = mpc.strategy.current
        before = solver.misses
        t0 = time.perf_counter()
        plan = mpc.step(x, v if k * p.dt >= 1.0 else np.zeros(2))
        feet, stance = mpc.foot_positions(plan, k * p.dt)
        dt = time.perf_counter() - t0
        (miss if mpc.strategy.current.misses > before else hit).append(dt)
        keep = {"com": x[:2], "feet": feet, "stance": stance, "jerk": plan.jerk[0]}
        for key, val in keep.items():
            rows[key].append(val)
        x = A @ x + B @ plan.jerk[0]
    caches = [s.structures._cache for s in mpc.strategy.solvers.values()]
    seen: set[int] = set()
    sbytes = sum(_nbytes(st, seen) for c in caches for st in c.values())
    return {
        "M": M,
        "M_P": M_P,
        "n": p.n_variables,
        "knots": len(hit) + len(miss),
        "structures": sum(len(c) for c in caches),
        "struct_bytes": sbytes,
        "hit_median": float(np.median(hit)),
        "miss_extra": float(np.median(miss) - np.median(hit)),
        "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _rss_walk(duration: float) -> dict:
    """Peak RSS (MiB) of ``run_scenario`` on a default forward walk of ``duration`` s."""
    from ..scenario import scenario_from_dict
    from .runner import run_scenario

    seg = [{"start": 0.0, "v": [0.0, 0.0]}, {"start": 1.0, "v": [0.1, 0.0]}]
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    tr = run_scenario(scenario_from_dict({"duration": duration, "segment": seg}))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"knots": len(tr.t), "base_mib": base, "rss_mib": rss}


def _nbytes(obj, seen: set[int]) -> int:
    """Bytes of the numpy arrays owned by ``obj`` (dataclass, tuple, list, dict), once each.

    Owned only (a view counts nothing): the per-structure bytes of the memory model. Not
    :meth:`~centauro_gait.planning.solve.structure.StructureCache.nbytes`, which counts what
    the cache holds, the base of a view too (model arrays that structures share: 4 % more on
    the M = 20 probe's cache), so that the fitted constants keep their meaning."""
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes if obj.base is None else 0
    if isinstance(obj, (tuple, list)):
        return sum(_nbytes(o, seen) for o in obj)
    if isinstance(obj, dict):
        return sum(_nbytes(o, seen) for o in obj.values())
    names = getattr(obj, "__dataclass_fields__", None) or getattr(obj, "__dict__", {})
    return sum(_nbytes(getattr(obj, f), seen) for f in names)


def _child(*args: str) -> dict:
    cmd = [sys.executable, "-m", "centauro_gait.walk.budget", *args]
    return json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)


def measure() -> dict:
    """Run the probes in fresh interpreters and fit the model's constants (printed as JSON)."""
    walks = [_child("--rss-walk", str(d)) for d in (50.0, 400.0)]
    knot = (walks[1]["rss_mib"] - walks[0]["rss_mib"]) * 2**20
    knot /= walks[1]["knots"] - walks[0]["knots"]
    probes = [_child("--probe", *a) for a in (("20", "2", "60"), ("40", "2", "40"))]
    probes += [_child("--probe", *a) for a in (("40", "5", "30"), ("80", "3", "20"))]
    probes += [_child("--probe", "120", "5", "12")]
    n = np.array([q["n"] for q in probes], float)
    M = np.array([q["M"] for q in probes], float)
    per = np.array([q["struct_bytes"] / q["structures"] for q in probes])
    mn, nn = np.linalg.lstsq(np.c_[M * n, n], per, rcond=None)[0]
    ip, ia = np.polyfit(np.log(n), np.log([q["hit_median"] for q in probes]), 1)
    extra = np.maximum([q["miss_extra"] for q in probes], 1e-6)
    bp, ba = np.polyfit(np.log(n), np.log(extra), 1)
    return {
        "BASE_MIB": walks[0]["base_mib"],
        "KNOT_BYTES": knot,
        "STRUCT_MN": mn,
        "STRUCT_N": nn,
        "ITER_A": math.exp(ia),
        "ITER_P": ip,
        "BUILD_A": math.exp(ba),
        "BUILD_P": bp,
        "walks": walks,
        "probes": probes,
    }


def _main(argv: list[str]) -> None:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # as the runner
        if argv[:1] == ["--probe"]:
            out = _probe(int(argv[1]), int(argv[2]), float(argv[3]))
        elif argv[:1] == ["--rss-walk"]:
            out = _rss_walk(float(argv[1]))
        else:
            out = measure()
    print(json.dumps(out, indent=None if argv[:1] != ["--measure"] else 1))


if __name__ == "__main__":  # python -m centauro_gait.walk.budget --measure
    _main(sys.argv[1:])

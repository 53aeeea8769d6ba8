"""The idle work of a prefetch not told the next command, in its parts (issue 20).

    python benchmarks/bench_speculation.py [--random 20] [--seed 11] [--old COMMIT]
                                           [--duration S] [--json FILE]

Walks the random 12 s walks of ``bench_mpc_random.py`` in closed loop with ``prefetch()``
(a joystick held: the speculation over the command classes, then the held command's own
prefetch) and ``gc.collect(1)`` after every step, as ``bench_mpc_random.timed_step`` does, and
records per period the thread CPU time (``time.thread_time``) of:

* ``idle``: the whole prefetch call;
* ``speculate``: ``CachedStrategy.speculate`` (its budget
  :data:`~centauro_gait.planning.solve.speculation.SPECULATION_BUDGET`);
* ``overrun``: ``speculate`` minus the budget (negative: within it);
* ``class_max``: the longest command class of the period (``CachedStrategy._speculate_class``);
* ``held``: ``idle`` minus ``speculate``, the held command's own part.

Median / p99 / max of each over every period. Not real-time: the harness times its own parts.
``--old``: the same walks first with the package of that commit (``git archive``) in a child
process, then with this checkout in another, one after the other (the same minutes); both
sides are written.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from load import uptime  # noqa: E402

PARTS = ("idle", "speculate", "overrun", "class_max", "held")


def _timed(cls, name: str, rec: dict, key: str, keep=sum) -> None:
    """Wrap ``cls.name`` so that its thread CPU time (s) goes into ``rec[key]`` (``keep``: how
    the calls of one period combine: ``sum`` or ``max``)."""
    orig = getattr(cls, name)

    def timed(self, *args, **kwargs):
        c = time.thread_time()
        try:
            return orig(self, *args, **kwargs)
        finally:
            rec[key] = keep((rec.get(key, 0.0), time.thread_time() - c))

    setattr(cls, name, timed)


def walks(n: int, seed: int, duration: float = np.inf) -> dict:
    """{part: (periods,) CPU ms} over the held random walks (at most ``duration`` s of each),
    in this process's package."""
    import gc

    from bench_mpc_random import prime, random_walks
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment
    from centauro_gait.planning.solve import speculation, strategies

    rec: dict = {}
    _timed(strategies.CachedStrategy, "speculate", rec, "speculate")
    _timed(strategies.CachedStrategy, "_speculate_class", rec, "class_max", max)
    out: dict = {k: [] for k in PARTS}
    for _, sc in random_walks(n, seed):
        p = sc.make_params()
        mpc, (A, B), x = WalkingMPC(p, fast=True), discretize(p.dt), np.zeros(6)
        prime(mpc, sc.v_ref(0.0), x)
        for k in range(int(round(min(sc.duration, duration) / p.dt))):
            t = k * p.dt
            plan = mpc.step(x, sc.v_ref(t))
            rec.clear()
            c = time.thread_time()
            mpc.prefetch()
            idle = time.thread_time() - c
            gc.collect(1)
            spec = rec.get("speculate", 0.0)
            got = (idle, spec, spec - speculation.SPECULATION_BUDGET, rec.get("class_max", 0.0))
            for key, s in zip(PARTS, (*got, idle - spec), strict=True):
                out[key].append(s * 1e3)
            acc = sc.push_force(t, t + p.dt) / p.mass
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
        gc.unfreeze()  # prime's freeze: the next walk starts from the same heap
    out["budget_ms"] = speculation.SPECULATION_BUDGET * 1e3
    return out


def summary(got: dict) -> dict:
    res: dict = {"budget_ms": got["budget_ms"], "periods": len(got["idle"])}
    for key in PARTS:
        q = np.percentile(got[key], [50, 99, 100])
        res[key] = dict(zip(("median_ms", "p99_ms", "max_ms"), map(float, q), strict=True))
    res["overrun"]["over_1ms"] = int((np.asarray(got["overrun"]) > 1.0).sum())
    return res


def side(src: Path, n: int, seed: int, duration: float, tmp: Path) -> dict:
    """:func:`summary` of :func:`walks` in a child process with the package under ``src``."""
    out = tmp / "side.json"
    from ab_fast_path import run_with_package

    cmd = [sys.executable, str(Path(__file__)), "--child", str(out), str(n), str(seed)]
    cmd += ["--duration", repr(duration)]
    run_with_package(src, cmd, dict(os.environ), "bench_speculation")
    return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--random", type=int, default=20, help="random walks")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--old", help="also the package of this commit, first, in a child process")
    ap.add_argument("--duration", type=float, default=np.inf, help="walk at most S s of each")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        import centauro_gait

        got = summary(walks(int(args.child[1]), int(args.child[2]), args.duration))
        Path(args.child[0]).write_text(json.dumps(got))
        print(centauro_gait.__file__)
        return
    if args.random < 1 or not args.duration > 0:
        ap.error("--random: at least 1 walk; --duration: over 0 s")
    res: dict = {"random": args.random, "seed": args.seed, "uptime_before": uptime()}
    res["duration_s"] = None if np.isinf(args.duration) else args.duration
    with tempfile.TemporaryDirectory() as tmp:
        if args.old:
            from ab_fast_path import export_src

            res["old_commit"] = args.old
            old = export_src(args.old, Path(tmp))
            res["old"] = side(old, args.random, args.seed, args.duration, Path(tmp))
        res["new"] = side(HERE.parent / "src", args.random, args.seed, args.duration, Path(tmp))
    res["uptime_after"] = uptime()
    for name in ("old", "new"):
        if name in res:
            r = res[name]
            print(f"{name}: " + "; ".join(
                f"{k} median / p99 / max {r[k]['median_ms']:.2f} / {r[k]['p99_ms']:.2f} / "
                f"{r[k]['max_ms']:.2f} ms" for k in PARTS))  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

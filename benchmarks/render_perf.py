"""The tables of docs/performance.md (and docs/method.md's support table) from the data files.

    python benchmarks/render_perf.py          # writes docs/data/perf_*.md, support_forms.md
    python docs/datarefs.py --write           # copies them into the pages' data-table blocks

Each table is read from the JSON file that its benchmark script wrote (named in the page
next to it): ``docs/data/bench_mpc.json`` (``bench_mpc.py``; ``bench_mpc_rt.json`` and
``bench_mpc_held_rt.json``, its ``--realtime`` runs told and not told the next command;
``bench_mpc_told_rt.json`` and ``bench_mpc_latched_rt.json``, told the next command and told the
command read after the step, minutes apart),
``bench_memory.json``, ``bench_horizon.json``, ``profile_mpc.json`` and
``profile_mpc_prefetch.json``, ``bench_support.json``. The numbers of the prose are markers
of ``docs/datarefs.py``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "docs" / "data"


def _load(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def f3(x: float) -> str:
    return f"{x:.3f}"


def _timing(rows: list[tuple[str, dict]]) -> str:
    out = ["| per iteration (ms) | median | p95 | p99 | max |", "|---|---|---|---|---|"]
    for label, s in rows:
        out.append(
            f"| {label} | {f3(s['median_ms'])} | {f3(s['p95_ms'])} | {f3(s['p99_ms'])} "
            f"| {f3(s['max_ms'])} |"
        )
    return "\n".join(out)


def targets(bm: dict) -> str:
    out = ["| target | this run | bound | |", "|---|---|---|---|"]
    for name, t in bm["targets"].items():
        met = "met" if t["met"] else "**not met**"
        out.append(f"| {name} | {f3(t['value'])} | {f3(t['bound'])} | {met} |")
    return "\n".join(out)


def targets_side(runs: dict[str, dict]) -> str:
    """Issue 20's targets of several runs side by side (``runs``: {column label: run})."""
    out = ["| target | " + " | ".join(runs) + " | bound |", "|---" * (len(runs) + 2) + "|"]
    first = next(iter(runs.values()))["targets"]
    for name, t in first.items():
        cells = []
        for bm in runs.values():
            r = bm["targets"][name]
            cells.append(f"{f3(r['value'])}" + ("" if r["met"] else " **not met**"))
        out.append(f"| {name} | " + " | ".join(cells) + f" | {f3(t['bound'])} |")
    return "\n".join(out)


def mpc(bm: dict) -> str:
    na, fa, pf = bm["naive"], bm["fast"], bm["prefetch"]
    rows = [
        ("naive rebuild + cold solve (`fast=False`), wall", na),
        ("**fast**, step, wall", fa),
        ("fast, step, CPU", fa["cpu"]),
        ("**fast + prefetch**, step, wall", pf),
        ("fast + prefetch, step, CPU", pf["cpu"]),
        ("fast + prefetch, idle work per period (not in the step), wall", pf["idle"]),
    ]
    q = bm["qpmpc"]
    if "median_ms" in q:
        label = f"qpmpc {q['version']} LIPM MPC (reference line, {q['n_variables']} variables"
        rows.append((label + ", no footsteps), wall", q))
    return _timing(rows)


def random_walks(bm: dict) -> str:
    rw = bm["random_walks"]
    return _timing(
        [
            ("naive, wall", rw["naive"]),
            ("**fast**, step, wall", rw["fast"]),
            ("fast, step, CPU", rw["fast"]["cpu"]),
            ("**fast + prefetch**, step, wall", rw["prefetch"]),
            ("fast + prefetch, step, CPU", rw["prefetch"]["cpu"]),
            ("fast + prefetch, idle work per period, wall", rw["prefetch"]["idle"]),
        ]
    )


def backends(bm: dict) -> str:
    ref = bm["backend_reference"]
    out = [
        f"| backend | median solve (ms) | largest deviation from {ref} (m) | failures | QPs |",
        "|---|---|---|---|---|",
    ]
    for name, r in bm["backends"].items():
        med = "-" if math.isnan(r["median_ms"]) else f3(r["median_ms"])
        out.append(f"| {name} | {med} | {r['max_dev']:.1e} | {r['failures']} | {r['n_qps']} |")
    return "\n".join(out)


def memory(mem: dict) -> str:
    out = [
        "| | peak RSS | after imports | walk's share | tracemalloc peak |",
        "|---|---|---|---|---|",
    ]
    for path in ("naive", "fast", "prefetch"):
        r = mem[path]
        out.append(
            f"| {path} | {r['peak_rss_mib']:.1f} MiB | {r['rss_after_import_mib']:.1f} MiB | "
            f"{mem['walk_rss_mib'][path]:.1f} MiB | {r['tracemalloc_peak_mib']:.1f} MiB |"
        )
    return "\n".join(out)


def horizons(hz: dict) -> str:
    out = [
        "| M | M_P | n | fast median | fast p99 | prefetch median | prefetch p99 | prefetch max "
        "| prefetch CPU p99 | idle median | naive median | naive p99 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    t = hz["table"]
    for a, b, c in zip(t["naive"], t["fast"], t["prefetch"], strict=True):
        out.append(
            f"| {b['M']} | {b['M_P']} | {b['n_variables']} | {f3(b['median_ms'])} | "
            f"{f3(b['p99_ms'])} | {f3(c['median_ms'])} | {f3(c['p99_ms'])} | {f3(c['max_ms'])} "
            f"| {f3(c['cpu']['p99_ms'])} | {f3(c['idle']['median_ms'])} | "
            f"{f3(a['median_ms'])} | {f3(a['p99_ms'])} |"
        )
    return "\n".join(out)


def kinds(pr: dict) -> str:
    out = [
        "| iteration kind | count | median (ms) | p95 (ms) | share of the time |",
        "|---|---|---|---|---|",
    ]
    for k, r in pr["kinds"].items():
        out.append(
            f"| {k} | {r['count']} ({100 * r['share']:.1f} %) | {f3(r['median_ms'])} | "
            f"{f3(r['p95_ms'])} | {100 * r['time_share']:.1f} % |"
        )
    return "\n".join(out)


def support_forms(bs: dict) -> str:
    out = [
        "| form | point-polygon violations (knots) | max outside (mm) | δp-hull violations "
        "| min δp-hull margin (mm) | tracking error per segment | worst lateral push (N) "
        "| worst sagittal push (N) | median MPC (ms) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for form, r in bs.items():
        w, p = r["report"], r["worst_push_N_recovery_off"]
        track = ", ".join(f"{v}: {100 * e:.1f} %" for v, e in w["tracking"])
        out.append(
            f"| `{form}` | {w['point_polygon_violations']} | "
            f"{w['point_polygon_max_outside_mm']:.1f} | {w['square_hull_violations']} | "
            f"{w['min_square_hull_margin_mm']:.1f} | {track} | {p['lateral_-y']:.0f} | "
            f"{p['sagittal_+x']:.0f} | {w['mpc_median_ms']:.2f} |"
        )
    return "\n".join(out)


def realtime(told: dict, held: dict) -> str:
    """The fast + prefetch step of the ``--realtime`` runs (``bench_mpc_rt.json``, told the
    next command; ``bench_mpc_held_rt.json``, not told): per walk set, wall and CPU, each
    step's least CPU time over the rounds, and the idle work's CPU time."""
    out = [
        "| walks | next command | median (wall) | p99 (wall) | max (wall) | max (CPU) "
        "| max of each step's least CPU over the rounds | idle CPU p99 / max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, key in (("`report`", None), ("20 random", "random_walks"), ("turning", "turning")):
        for mode, bm in (("told", told), ("held", held)):
            s = bm if key is None else bm.get(key)
            if not s:
                continue
            pf = s["prefetch"]
            least = pf.get("cpu_least_over_rounds") or {}
            lo = f3(least["max_ms"]) if least else "–"
            idle = pf.get("idle_cpu")
            ic = f"{f3(idle['p99_ms'])} / {f3(idle['max_ms'])}" if idle else "–"
            out.append(
                f"| {label} | {mode} | {f3(pf['median_ms'])} | {f3(pf['p99_ms'])} "
                f"| {f3(pf['max_ms'])} | {f3(pf['cpu']['max_ms'])} | {lo} | {ic} |"
            )
    return "\n".join(out)


def tables() -> dict[str, str]:
    """{file name in docs/data: markdown table} from the data files."""
    bm = _load("bench_mpc.json")
    return {
        "perf_targets.md": targets(bm),
        "perf_targets_rt.md": targets(_load("bench_mpc_rt.json")),
        "perf_targets_held_rt.md": targets(_load("bench_mpc_held_rt.json")),
        "perf_targets_told_latched_rt.md": targets_side(
            {
                "told (`next`)": _load("bench_mpc_told_rt.json"),
                "latched": _load("bench_mpc_latched_rt.json"),
            }
        ),
        "perf_rt.md": realtime(_load("bench_mpc_rt.json"), _load("bench_mpc_held_rt.json")),
        "perf_mpc.md": mpc(bm),
        "perf_random.md": random_walks(bm),
        "perf_backends.md": backends(bm),
        "perf_memory.md": memory(_load("bench_memory.json")),
        "perf_horizon.md": horizons(_load("bench_horizon.json")),
        "perf_profile.md": kinds(_load("profile_mpc.json")),
        "perf_profile_prefetch.md": kinds(_load("profile_mpc_prefetch.json")),
        "support_forms.md": support_forms(_load("bench_support.json")),
    }


def main(argv: list[str] | None = None) -> None:
    import argparse

    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    for name, text in tables().items():
        (DATA / name).write_text(text + "\n")
        print(f"wrote docs/data/{name}")


if __name__ == "__main__":
    main()

"""A back-to-back and a paced run of ``bench_mpc.py`` side by side: what pacing costs each path.

    python benchmarks/paced_summary.py BACK_TO_BACK.json PACED.json [--json FILE]

Both files are ``bench_mpc.py --json`` outputs, the second with ``--paced`` (refused otherwise,
exit 2). For ``report`` (naive, fast, prefetch, qpmpc), the turning walk and the random walks
(naive, fast, prefetch): the step's wall median / p99 / max in each run and the ratios paced /
back to back, the paced run's overruns and latency max, and qpmpc's median and p99 over the
prefetch path's in each run (> 1: ours faster). Ratios are of runs made minutes apart, so they
carry the machine's drift between them: quote both runs' loads (written under ``uptime``).
"""

from __future__ import annotations

import argparse
import json
import sys

SETS = {"report": ("naive", "fast", "prefetch", "qpmpc"), "turning": ("naive", "fast", "prefetch")}
SETS["random_walks"] = ("naive", "fast", "prefetch")
QUANTILES = ("median_ms", "p99_ms", "max_ms")


def _entries(run: dict, name: str) -> dict:
    return run if name == "report" else run.get(name, {})


def summarise(b2b: dict, paced: dict) -> dict:
    """The side-by-side figures (module docstring)."""
    out: dict = {"uptime": {}}
    for tag, run in (("back_to_back", b2b), ("paced", paced)):
        out["uptime"][tag] = [run.get("uptime_before"), run.get("uptime_after")]
    for name, paths in SETS.items():
        a, b = _entries(b2b, name), _entries(paced, name)
        for path in paths:
            if "median_ms" not in a.get(path, {}) or "median_ms" not in b.get(path, {}):
                continue
            ea, eb = a[path], b[path]
            row = {"back_to_back": {q: ea[q] for q in QUANTILES}}
            row["paced"] = {q: eb[q] for q in QUANTILES}
            row["ratio"] = {q: eb[q] / ea[q] for q in QUANTILES}
            row["overruns"] = eb.get("overruns")
            row["periods"] = eb.get("periods", eb.get("iterations"))  # the walks: iterations
            row["latency_max_ms"] = eb.get("latency", {}).get("max_ms")
            out.setdefault(name, {})[path] = row
    q = out.get("report", {})
    if "qpmpc" in q and "prefetch" in q:
        out["qpmpc_over_prefetch"] = {
            tag: {k: q["qpmpc"][tag][k] / q["prefetch"][tag][k] for k in ("median_ms", "p99_ms")}
            for tag in ("back_to_back", "paced")
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("back_to_back", help="bench_mpc.py --json of a back-to-back run")
    ap.add_argument("paced", help="bench_mpc.py --json of a --paced run")
    ap.add_argument("--json", help="write the summary to this file")
    args = ap.parse_args()
    runs = []
    for f in (args.back_to_back, args.paced):
        try:
            with open(f) as fh:
                runs.append(json.load(fh))
        except (OSError, ValueError) as exc:
            ap.error(f"{f}: not a readable bench_mpc.py --json file ({exc})")
    if runs[0].get("paced") is not None or runs[1].get("paced") is None:
        ap.error(f"{args.back_to_back} must be a back-to-back run and {args.paced} a --paced one")
    out = summarise(*runs)
    for name in SETS:
        for path, r in out.get(name, {}).items():
            a, b, k = r["back_to_back"], r["paced"], r["ratio"]
            print(
                f"{name:12s} {path:8s} median {a['median_ms']:.3f} -> {b['median_ms']:.3f} ms "
                f"({k['median_ms']:.2f}x), p99 {a['p99_ms']:.3f} -> {b['p99_ms']:.3f} "
                f"({k['p99_ms']:.2f}x), max {a['max_ms']:.3f} -> {b['max_ms']:.3f}; "
                f"{r['overruns']} overruns"
            )
    for tag, r in out.get("qpmpc_over_prefetch", {}).items():
        print(f"qpmpc / prefetch ({tag}): median {r['median_ms']:.2f}x, p99 {r['p99_ms']:.2f}x")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    sys.exit(main())

"""Standard figures of a study table: the push-recovery map and heat maps over two inputs.

Every figure is computed from the table alone (``DIR/study.parquet``) and its numbers are
written next to it as JSON (``push_map.json``, ``heatmap_VALUE.json``) and as markdown tables
(``push_map.md``, ``heatmap_VALUE.md``), so the figures of docs/studies.md come from files a
script wrote.

* Push-recovery map (push studies): per search the largest survivable push
  (:func:`.tasks.largest_push`: the largest force survived below the smallest failed one),
  drawn on a polar plot over the push direction, one curve per gait instant, one panel per
  case (planner and ``params.*`` values); a filled marker at the rim is a search that survived
  the cap ("at least").
* Heat map (walks studies with ``[figures] heatmap = {x, y, value}``, or a list of them:
  ``heatmap_VALUE.png`` and ``.json``): the mean of ``value``
  over the walks of each (x, y) cell that ended ``ok``; a cell with any other exit class shows
  their count (``n✗``) and is hatched: a fall is never averaged as a success.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError
from ..runs.storage import write_text
from . import table as tbl
from .study import PUSH_KINDS, study_from_text
from .tasks import largest_push


def _label(row: dict) -> str:
    extra = [f"{k[7:]}={row[k]}" for k in sorted(row) if k.startswith("params.")]
    return ", ".join([f"planner {row['planner']}"] + extra)


def push_map(rows: list[dict], cap: float) -> list[dict[str, Any]]:
    """One entry per search: case, label, instant (s), angle (deg), largest push (N),
    smallest failed (N or None), at_cap, walks."""
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        if r["search_key"] is not None:  # (the undisturbed walks of named instants)
            by[r["search_key"]].append(r)
    out = []
    for key, rs in by.items():
        first = min(rs, key=lambda r: (r["round"], r["probe"]))
        out.append(
            {
                "search": first["search"],
                "search_key": key,
                "case": first["index"],
                "label": _label(first),
                "instant": first["push_start"],
                "gait_instant": first.get("gait_instant"),
                "angle": first["push_angle"],
                "walks": len(rs),
                "exit_classes": sorted({r["exit_class"] for r in rs}),
                **largest_push(rs, cap),
            }
        )
    return sorted(out, key=lambda e: e["search"])


def summarize_map(entries: list[dict]) -> list[dict[str, Any]]:
    """Per case and instant: the weakest direction and its push (N), and the mean over
    directions (N)."""
    by: dict[tuple, list[dict]] = defaultdict(list)
    for e in entries:
        by[(e["case"], e["label"], e["instant"])].append(e)
    out = []
    for (case, label, instant), es in sorted(by.items()):
        worst = min(es, key=lambda e: e["largest"])
        out.append(
            {
                "case": case,
                "label": label,
                "instant": instant,
                "weakest_angle": worst["angle"],
                "weakest_push": worst["largest"],
                "mean_push": sum(e["largest"] for e in es) / len(es),
                "directions": len(es),
                "at_cap": sum(e["at_cap"] for e in es),
            }
        )
    return out


def push_map_md(entries: list[dict]) -> str:
    """The push-recovery map as a markdown table (``push_map.md``): one line per case and
    instant, one column per direction (N; ``400+``: survived the cap), and the weakest."""
    angles = sorted({e["angle"] for e in entries}, key=lambda a: a % 360)
    head = "| case | push at | " + " | ".join(f"{a % 360:g}°" for a in angles) + " | weakest |"
    lines = [head, "|" + "---|" * (len(angles) + 3)]
    for row in summarize_map(entries):
        es = {
            e["angle"]: e
            for e in entries
            if e["case"] == row["case"] and e["instant"] == row["instant"]
        }
        cells = [
            f"{es[a]['largest']:.0f}+" if es[a]["at_cap"] else f"{es[a]['largest']:.0f}"
            for a in angles
        ]
        weakest = f"{row['weakest_push']:.0f} N at {row['weakest_angle'] % 360:g}°"
        if row["at_cap"] == row["directions"]:  # no weakest direction below the cap
            weakest = f"{row['weakest_push']:.0f}+ N in every direction"
        name = next(iter(es.values())).get("gait_instant")
        at = f"{name} ({row['instant']:g} s)" if name else f"{row['instant']:g} s"
        lines.append(f"| {row['label']} | {at} | " + " | ".join(cells) + f" | {weakest} |")
    return "\n".join(lines) + "\n"


def heatmap_md(cells: list[dict], x: str, y: str, value: str) -> str:
    """A heat map as a markdown table (``heatmap_VALUE.md``): rows y, columns x, the mean of
    ``value`` over the ok walks (``n✗``: walks not ok in the cell)."""
    xs = sorted({c["x"] for c in cells}, key=_sort_key)
    ys = sorted({c["y"] for c in cells}, key=_sort_key)
    by = {(c["x"], c["y"]): c for c in cells}
    lines = [f"| {y} \\ {x} | " + " | ".join(str(v) for v in xs) + " |"]
    lines.append("|" + "---|" * (len(xs) + 1))
    for yv in ys:
        out = []
        for xv in xs:
            c = by.get((xv, yv))
            text = "" if c is None or c["mean"] is None else f"{c['mean']:.4g}"
            if c is not None and c["not_ok"]:
                text += f" ({c['not_ok']}✗)"
            out.append(text.strip())
        lines.append(f"| {yv} | " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def plot_push_map(entries: list[dict], cap: float, path: Path, title: str = "") -> Path:
    """The polar push-recovery map of :func:`push_map` entries, one panel per case."""
    import matplotlib.pyplot as plt

    cases = sorted({(e["case"], e["label"]) for e in entries})
    instants = sorted({e["instant"] for e in entries})
    fig, axes = plt.subplots(
        1,
        len(cases),
        subplot_kw={"projection": "polar"},
        figsize=(4.6 * len(cases), 4.8),
        squeeze=False,
    )
    rmax = max([e["largest"] for e in entries] + [1.0]) * 1.08
    for ax, (case, label) in zip(axes[0], cases, strict=True):
        for j, t in enumerate(instants):
            es = sorted(
                (e for e in entries if e["case"] == case and e["instant"] == t),
                key=lambda e: e["angle"] % 360,
            )
            if not es:
                continue
            th = [math.radians(e["angle"]) for e in es] + [math.radians(es[0]["angle"])]
            r = [e["largest"] for e in es] + [es[0]["largest"]]
            name = es[0].get("gait_instant")
            at = f"{name} ({t:g} s)" if name else f"{t:g} s"
            (line,) = ax.plot(th, r, "-o", ms=3, color=f"C{j}", label=f"push at {at}")
            capped = [(a, b) for a, b, e in zip(th, r, es + [es[0]], strict=True) if e["at_cap"]]
            if capped:
                ax.plot(*zip(*capped, strict=True), "s", ms=6, color=line.get_color())
        ax.set_rmax(rmax)
        ax.set_title(label, fontsize=10)
        ax.tick_params(labelsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(instants), fontsize=9)
    fig.suptitle(title or f"largest survivable push (N), squares: at least the cap {cap:g} N")
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def heatmap(rows: list[dict], x: str, y: str, value: str) -> list[dict[str, Any]]:
    """Cells of the heat map: x, y, mean of ``value`` over the ``ok`` walks (None if none),
    walks, not_ok (count of other exit classes)."""
    for name in (x, y, value):
        if rows and name not in rows[0]:
            raise ScenarioError(
                f"[figures] heatmap: no column {name!r} in the table; columns: {sorted(rows[0])}"
            )
    cells: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        cells[(r[x], r[y])].append(r)
    out = []
    for (xv, yv), rs in sorted(cells.items(), key=lambda kv: (str(kv[0][0]), str(kv[0][1]))):
        ok = [r[value] for r in rs if r["exit_class"] == "ok" and r[value] is not None]
        out.append(
            {
                "x": xv,
                "y": yv,
                "mean": sum(ok) / len(ok) if ok else None,
                "walks": len(rs),
                "not_ok": sum(r["exit_class"] != "ok" for r in rs),
            }
        )
    return out


def plot_heatmap(cells: list[dict], x: str, y: str, value: str, path: Path) -> Path:
    """Draw the heat map of :func:`heatmap` cells."""
    import matplotlib.pyplot as plt
    import numpy as np

    xs = sorted({c["x"] for c in cells}, key=_sort_key)
    ys = sorted({c["y"] for c in cells}, key=_sort_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 2.5, 0.8 * len(ys) + 1.8))
    for c in cells:
        i, j = ys.index(c["y"]), xs.index(c["x"])
        if c["mean"] is not None:
            grid[i, j] = c["mean"]
    im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    for c in cells:
        i, j = ys.index(c["y"]), xs.index(c["x"])
        text = "" if c["mean"] is None else f"{c['mean']:.3g}"
        if c["not_ok"]:
            text += f"\n{c['not_ok']}✗"
            ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", lw=0))
        bright = c["mean"] is not None and im.norm(c["mean"]) > 0.6
        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="k" if bright else "w")
    ax.set_xticks(range(len(xs)), [str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    fig.colorbar(im, ax=ax, label=f"{value} (mean over ok walks)")
    ax.set_title(f"{value}; ✗: walks not ok (fall, solver, ...)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def heatmap_specs(figures: dict) -> list[dict[str, str]]:
    """The heat maps of a ``[figures]`` table: ``heatmap = {x, y, value}`` or a list of them
    (``value`` default ``tracking_error``); ScenarioError naming the bad entry."""
    spec = figures.get("heatmap", [])
    specs = spec if isinstance(spec, list) else [spec]
    out = []
    for i, s in enumerate(specs):
        where = f"[figures] heatmap[{i}]" if isinstance(spec, list) else "[figures] heatmap"
        if not isinstance(s, dict) or set(s) - {"x", "y", "value"} or not {"x", "y"} <= set(s):
            raise ScenarioError(
                f"{where} must be {{x = COLUMN, y = COLUMN, value = COLUMN}} (value optional), "
                f"got {s!r}"
            )
        s = {"value": "tracking_error", **s}
        if not all(isinstance(v, str) for v in s.values()):
            raise ScenarioError(f"{where}: x, y and value are column names (strings), got {s!r}")
        out.append(s)
    return out


def _sort_key(v):
    return (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))


def exit_counts(rows: list[dict]) -> dict[str, int]:
    """Walks per exit class (every class of ``tasks.EXIT_CLASSES``, 0 included)."""
    from .tasks import EXIT_CLASSES

    return {c: sum(r["exit_class"] == c for r in rows) for c in EXIT_CLASSES}


def run_figures(rows: list[dict]) -> dict[str, Any]:
    """The walks' own cost in a push map's JSON: the sum of the tasks' wall times (s) and, for
    closed-loop walks, of the simulated time (s) and their ratio; and the undisturbed walks
    of named instants (``physics_push``): per case its exit class and gait instants (s)."""
    out: dict[str, Any] = {"walks_wall_s": sum(r["wall_s"] or 0.0 for r in rows)}
    if rows and "sim_time" in rows[0]:
        sim = sum(r["sim_time"] or 0.0 for r in rows)
        out.update(simulated_s=sim, wall_per_simulated=out["walks_wall_s"] / sim if sim else None)
        out.update(_closed_loop_probes([r for r in rows if r["search_key"] is not None]))
    refs = [r for r in rows if r["search_key"] is None and "gait_instants" in r]
    if refs:
        out["undisturbed"] = [
            {
                "case": r["index"],
                "label": _label(r),
                "exit_class": r["exit_class"],
                "duration": r["duration"],
                "gait_instants": json.loads(r["gait_instants"]) if r["gait_instants"] else None,
            }
            for r in refs
        ]
    return out


def _closed_loop_probes(probes: list[dict]) -> dict[str, Any]:
    """How the closed-loop probes of a push map ended: falls whose reason is the balance
    controller's QP (``controller failed``, a fall of the loop), the latest fall after the
    push's end (s: is ``settle`` long enough?), and the largest stance-wheel slip (m) and base
    tilt off the plan (deg) of the probes that survived."""
    falls = [r for r in probes if r["exit_class"] in ("fall", "solver")]
    ok = [r for r in probes if r["survived"]]
    delays = [r["fall_time"] - r["push_start"] - r["push_duration"] for r in falls]
    return {
        "probe_falls": len(falls),
        "probe_falls_controller_qp": sum(
            str(r["reason"]).startswith("controller failed") for r in falls
        ),
        "probe_falls_mpc": sum(r["exit_class"] == "solver" for r in falls),
        "fall_after_push_end_max_s": max(delays) if delays else None,
        "fall_after_push_end_min_s": min(delays) if delays else None,
        "survived_slip_max_m": max((r["slip_max"] for r in ok), default=None),
        "survived_tilt_error_max_deg": max((r["tilt_error_max_deg"] for r in ok), default=None),
    }


def standard_figures(table: Path, out: Path) -> list[Path]:
    """The figures of the study in ``table`` (and their JSON), written into ``out``."""
    rows, meta = tbl.read_rows(table)
    study = study_from_text(meta["study"], default_name=meta.get("study_name", "study"))
    written: list[Path] = []
    if study.kind in PUSH_KINDS and rows:
        entries = push_map(rows, study.search.cap)
        data = {
            "study": study.name,
            "study_sha256": meta["study_sha256"],
            "library_version": meta["library_version"],
            "cap": study.search.cap,
            "resolution": study.search.resolution,
            "push_duration": study.search.duration,
            "walks": len(rows),
            "exit_classes": exit_counts(rows),
            **run_figures(rows),
            "summary": summarize_map(entries),
            "searches": entries,
        }
        written.append(write_text(out / "push_map.json", json.dumps(data, indent=1) + "\n"))
        written.append(write_text(out / "push_map.md", push_map_md(entries)))
        written.append(plot_push_map(entries, study.search.cap, out / "push_map.png"))
    for spec in heatmap_specs(study.figures):
        if not rows:
            break
        x, y, value = spec["x"], spec["y"], spec["value"]
        cells = heatmap(rows, x, y, value)
        data = {"study": study.name, "x": x, "y": y, "value": value, "walks": len(rows)}
        data.update(exit_classes=exit_counts(rows), cells=cells)
        name = f"heatmap_{value}"
        written.append(write_text(out / f"{name}.json", json.dumps(data, indent=1) + "\n"))
        written.append(write_text(out / f"{name}.md", heatmap_md(cells, x, y, value)))
        written.append(plot_heatmap(cells, x, y, value, out / f"{name}.png"))
    return written


def main(argv: list[str] | None = None) -> int:
    """``python -m centauro_gait.studies.figures DIR/study.parquet OUT``: the figures again."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m centauro_gait.studies.figures TABLE OUT_DIR", file=sys.stderr)
        return 2
    Path(args[1]).mkdir(parents=True, exist_ok=True)
    for path in standard_figures(Path(args[0]), Path(args[1])):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

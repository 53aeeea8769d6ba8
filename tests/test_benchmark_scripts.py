"""The timing benchmarks run end to end on tiny inputs (no other test runs them:
``bench_horizon.py``'s prefetch child failed for several passes before anyone noticed). Nothing
here asserts a time (the benchmarks print and judge their own figures): only that each script
runs its children and writes what its readers take, finite and of the expected size."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script: str, *args) -> None:
    cmd = [sys.executable, str(BENCH / script), *map(str, args)]
    subprocess.run(cmd, cwd=BENCH, check=True, capture_output=True, text=True, timeout=600)


def test_bench_horizon_writes_every_path_and_m(tmp_path):
    out = tmp_path / "horizon.json"
    _run("bench_horizon.py", "--M", 20, 30, "--duration", 2.0, "--json", out)
    d = json.loads(out.read_text())
    for path in ("naive", "fast", "prefetch"):
        rows = d["table"][path]
        assert [r["M"] for r in rows] == [20, 30]
        assert all(r["iterations"] == 40 and np.isfinite(r["median_ms"]) for r in rows)
        assert np.isfinite(d["growth_exponent"][path]["median"])
    assert all("idle" in r for r in d["table"]["prefetch"])


def test_ab_prefetch_times_both_sides_on_the_same_walks(tmp_path):
    out = tmp_path / "ab.json"
    _run("ab_prefetch.py", "--old", "HEAD", "--rounds", 1, "--random", 1, "--json", out)
    d = json.loads(out.read_text())
    assert d["old"]["steps"] == d["new"]["steps"] == 240  # one 12 s walk at Δt = 0.05 s
    assert all(np.isfinite(v) for v in d["ratio_new_over_old_cpu"].values())
    for side in ("old", "new"):  # the idle work after each step: a period's CPU, not zero
        assert 0 < d[side]["idle_cpu"]["median_ms"] <= d[side]["idle_cpu"]["max_ms"] < 1e3


def test_bench_idle_work_times_every_mode(tmp_path):
    out = tmp_path / "idle.json"
    modes = "told,held,busy,sleep,late,again,spin,sleep_spin,held_sleep,held_again"
    _run("bench_idle_work.py", "--random", 1, "--rounds", 1, "--duration", 0.5, "--modes", modes,
         "--json", out)  # fmt: skip
    d = json.loads(out.read_text())
    assert set(d["modes"]) == set(modes.split(","))
    assert set(d["walks"]) == {"report", "random0"}
    for f in d["modes"].values():
        assert 0 < f["steps"] <= 40 and np.isfinite(f["median_ms"]) and np.isfinite(f["p99_ms"])
    assert d["modes"]["told"]["median_over_told"] == 1.0
    # busy spends held's idle CPU: its idle work takes at least as long as held's, give or take
    assert d["modes"]["busy"]["idle_cpu_median_ms"] > 0.5 * d["modes"]["held"]["idle_cpu_median_ms"]


def test_bench_mpc_random_refuses_a_lead_past_the_period():
    cmd = [sys.executable, str(BENCH / "bench_mpc_random.py"), "--random", "1", "--paced", "0.05"]
    got = subprocess.run(cmd, cwd=BENCH, capture_output=True, text=True, timeout=120)
    assert got.returncode == 2
    last = got.stderr.strip().splitlines()[-1]
    assert last.endswith("--paced: LEAD must be at least 0 s and under the period Δt (0.05 s)")
    assert "Traceback" not in got.stderr


def test_bench_mpc_paced_paces_every_path_and_scenario(tmp_path):
    """``--paced LEAD`` of bench_mpc.py, which passes it to bench_mpc_random.py's walk set:
    every scenario and path paced, the second prefetch call recorded where there is one (told
    the command read after the step: ``latched``)."""
    out = tmp_path / "mpc.json"
    _run("bench_mpc.py", "--duration", 0.5, "--rounds", 1, "--random", 1, "--no-backends",
         "--png", "", "--paced", 0.0015, "--prefetch-command", "latched",
         "--json", out)  # fmt: skip
    d = json.loads(out.read_text())
    assert d["paced"] == {"lead_s": 0.0015} and d["duration_s"] == 0.5
    assert d["prefetch_command"] == d["random_walks"]["prefetch_command"] == "latched"
    assert d["random_walks"]["paced"] == {"lead_s": 0.0015}
    assert d["random_walks"]["duration_s"] == 0.5
    assert d["iterations_per_round"] == d["turning"]["iterations_per_round"] == 10
    sets = [d, d["turning"], d["random_walks"]]
    entries = [s[p] for s in sets for p in ("naive", "fast", "prefetch")]
    if "note" not in d["qpmpc"]:  # the bench extra installed: its reference line paced too
        entries.append(d["qpmpc"])
    for e in entries:  # 0.5 s at Δt = 0.05 s, each step at least its own time from its start
        assert e.get("periods", e.get("iterations")) == 10 and 0 <= e["overruns"] <= 10
        lat = e["latency"]
        assert lat["max_ms"] >= e["max_ms"] and lat["median_ms"] >= e["median_ms"]
    for s in sets:  # the second call: prefetch only
        again = s["prefetch"]["again_cpu"]
        assert 0 < again["median_ms"] <= again["max_ms"] < 1e3
        assert "again_cpu" not in s["fast"] and "again_cpu" not in s["naive"]
    assert d["targets"]["walks prefetch (latency) max <= 2 ms"]["bound"] == 2.0


def test_paced_summary_divides_the_runs_and_refuses_them_swapped(tmp_path):
    def run(scale: float, paced) -> dict:
        e = {"median_ms": 1.0 * scale, "p99_ms": 2.0 * scale, "max_ms": 4.0 * scale}
        if paced is not None:
            e |= {"overruns": 1, "periods": 10, "latency": {"max_ms": 9.0}}
        q = {k: 3 * v for k, v in e.items() if k.endswith("_ms")}
        return {"paced": paced, "naive": e, "fast": e, "prefetch": e, "qpmpc": q,
                "turning": {"prefetch": e}}  # fmt: skip

    a, b, out = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "s.json"
    a.write_text(json.dumps(run(1.0, None)))
    b.write_text(json.dumps(run(1.5, {"lead_s": 0.0})))
    _run("paced_summary.py", a, b, "--json", out)
    d = json.loads(out.read_text())
    for row in (d["report"]["prefetch"], d["turning"]["prefetch"]):
        assert row["ratio"] == pytest.approx({"median_ms": 1.5, "p99_ms": 1.5, "max_ms": 1.5})
        assert row["overruns"] == 1 and row["periods"] == 10 and row["latency_max_ms"] == 9.0
    assert d["qpmpc_over_prefetch"]["paced"] == pytest.approx({"median_ms": 3.0, "p99_ms": 3.0})
    cmd = [sys.executable, str(BENCH / "paced_summary.py"), str(b), str(a)]
    got = subprocess.run(cmd, cwd=BENCH, capture_output=True, text=True, timeout=60)
    assert got.returncode == 2 and "Traceback" not in got.stderr
    assert got.stderr.strip().splitlines()[-1].endswith("a --paced one")


def test_bench_speculation_splits_the_idle_work(tmp_path):
    out = tmp_path / "spec.json"
    _run("bench_speculation.py", "--random", 1, "--duration", 1.0, "--old", "HEAD", "--json", out)
    d = json.loads(out.read_text())
    for side in ("old", "new"):
        r = d[side]
        assert r["periods"] == 20 and r["budget_ms"] > 0
        assert 0 < r["speculate"]["max_ms"] <= r["idle"]["max_ms"]
        assert r["class_max"]["max_ms"] <= r["speculate"]["max_ms"]
        assert r["overrun"]["max_ms"] == pytest.approx(r["speculate"]["max_ms"] - r["budget_ms"])

"""The sweep's independent checker (benchmarks/check_run.py) flags hand-made violations.

A short clean walk written by the CLI passes; copies of its files with one defect each (a ZMP
outside, a sliding foot, a footspan breach, a NaN) and a synthetic two-knot run whose ZMP leaves
the polygon only between the knots are flagged, in the right class and at the right knot.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from centauro_gait.cli import main  # noqa: E402
from check_run import check_run  # noqa: E402

SCENARIO = """duration = 3.0
[[segment]]
start = 0.0
v = [0.1, 0.0]
"""


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("check_run")
    (d / "walk.toml").write_text(SCENARIO)
    out = d / "run"
    code = main(["walk", "--scenario", str(d / "walk.toml"), "--out", str(out), "--no-plots"])
    assert code == 0
    return out


def _load(run: Path) -> tuple[dict, dict]:
    with np.load(run / "trajectory.npz") as z:
        arr = {k: np.array(z[k]) for k in z.files}
    return arr, json.loads((run / "summary.json").read_text())


def _write(d: Path, arr: dict, summ: dict) -> Path:
    d.mkdir()
    np.savez(d / "trajectory.npz", **arr)
    (d / "summary.json").write_text(json.dumps(summ))
    return d


def _kinds(res) -> dict:
    return {v.kind: v for v in res.violations}


def test_clean_walk_passes(clean_run):
    res = check_run(clean_run)
    assert res.knots == 60
    assert res.clean, [v.detail for v in res.violations]
    arr, _ = _load(clean_run)
    assert (~arr["stance"]).any()  # the walk holds swings, so stance changes are checked


def test_zmp_outside_at_a_knot(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    arr["com"][30, 0] += 1.0  # the ZMP 1 m ahead of every foot
    arr["zmp"][30, 0] += 1.0
    v = _kinds(check_run(_write(tmp_path / "r", arr, summ)))
    assert v["zmp_knot"].knot == 30 and v["zmp_knot"].value > 0.5


def test_sliding_foot(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    k = int(np.flatnonzero(arr["stance"][:, 0] & np.roll(arr["stance"][:, 0], 1))[5])
    run_len = np.flatnonzero(~arr["stance"][k:, 0])
    end = k + (int(run_len[0]) if run_len.size else len(arr["t"]) - k)
    arr["feet"][k:end, 0, 1] += 1e-7  # a stance foot drifts 0.1 µm mid-run
    v = _kinds(check_run(_write(tmp_path / "r", arr, summ)))
    assert v["slide"].knot == k and v["slide"].value == pytest.approx(1e-7, rel=1e-3)
    assert "zmp_knot" not in v and "footspan" not in v


def test_footspan_bounds_from_the_params(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    summ["params"]["footspan_fb_max"] = [0.85, 0.2]  # the 0.9 m stance is longer
    v = _kinds(check_run(_write(tmp_path / "r", arr, summ)))
    assert v["footspan"].knot == 0 and v["footspan"].value == pytest.approx(0.05, abs=1e-6)
    arr2, summ2 = _load(clean_run)
    summ2["params"]["footspan_lr_min"] = [-0.3, 0.55]  # left-right 0.5 m < 0.55 m
    v = _kinds(check_run(_write(tmp_path / "r2", arr2, summ2)))
    assert v["footspan"].knot == 0 and v["footspan"].value == pytest.approx(0.05, abs=1e-6)


def test_nan_is_flagged(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    arr["com_vel"][17, 1] = math.nan
    res = check_run(_write(tmp_path / "r", arr, summ))
    assert _kinds(res)["nonfinite"].knot == 17 and res.first_time == pytest.approx(0.85)


def test_unreadable_file_is_flagged(clean_run, tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    (d / "trajectory.npz").write_bytes((clean_run / "trajectory.npz").read_bytes()[:200])
    (d / "summary.json").write_text((clean_run / "summary.json").read_text())
    assert list(_kinds(check_run(d))) == ["file"]


def _two_knots(summ: dict, vx: float) -> dict:
    """Two knots on a fixed 0.9 × 0.5 m stance, the ZMP 0.5 mm inside the front edge at both;
    over the first interval ċ = vx and a push a = -2 vx / Δt (no jerk) bring the CoM back to
    the same place, the ZMP bulging vx Δt / 4 forward in between."""
    dt = 0.05
    x0 = 0.45 - 5e-4
    feet = np.array([[0.45, 0.25], [0.45, -0.25], [-0.45, -0.25], [-0.45, 0.25]])
    arr = {
        "t": np.array([0.0, dt]),
        "com": np.array([[x0, 0.0], [x0, 0.0]]),
        "com_vel": np.array([[vx, 0.0], [-vx, 0.0]]),
        "com_acc": np.zeros((2, 2)),
        "zmp": np.array([[x0, 0.0], [x0, 0.0]]),
        "feet": np.array([feet, feet]),
        "stance": np.ones((2, 4), dtype=bool),
        "jerk": np.zeros((2, 2)),
        "push_acc": np.array([[-2 * vx / dt, 0.0], [0.0, 0.0]]),
        "dt": np.array(dt),
        "format_version": np.array(1),
    }
    p = summ["params"]
    p.update(T=3.0, beta=0.8, g=9.81, h=0.73, stance_length=0.9, stance_width=0.5)
    return arr


@pytest.mark.parametrize("vx, flagged", [(0.2, True), (0.02, False)])
def test_excursion_only_between_knots(clean_run, tmp_path, vx, flagged):
    _, summ = _load(clean_run)
    arr = _two_knots(summ, vx)
    res = check_run(_write(tmp_path / "r", arr, summ))
    v = _kinds(res)
    assert "records" not in v and "zmp_knot" not in v  # consistent rows, inside at the knots
    if flagged:  # 0.2 m/s: 2.5 mm out at mid-interval
        assert list(v) == ["zmp_between"], [x.detail for x in res.violations]
        assert v["zmp_between"].knot == 0 and 0 < v["zmp_between"].t < 0.05
        assert v["zmp_between"].worst == pytest.approx(0.2 * 0.05 / 4 - 5e-4, abs=2e-4)
    else:  # 0.02 m/s: 0.25 mm bulge, inside the 1 mm tolerance
        assert res.clean, [x.detail for x in res.violations]


def test_fewer_than_three_feet(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    arr["stance"][40, :2] = False
    v = _kinds(check_run(_write(tmp_path / "r", arr, summ)))
    assert v["stance"].knot == 40 and v["stance"].value == 2


def test_divergent_dcm(clean_run, tmp_path):
    arr, summ = _load(clean_run)
    arr["com_vel"][30, 1] += 4.0  # ξ moves 4/ω = 1.1 m sideways, 0.8 m beyond any foot
    v = _kinds(check_run(_write(tmp_path / "r", arr, summ)))
    assert v["dcm"].knot == 30 and v["dcm"].value > 0.3

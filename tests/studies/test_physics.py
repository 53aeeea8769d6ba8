"""A physics study: closed-loop MuJoCo walks as rows, checked against the files the CLI's
``walk --physics`` writes for the same walks (sim_summary.json, summary.json, sim.npz)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from centauro_gait.studies.execute import run_study
from centauro_gait.studies.study import load_study, study_from_text
from centauro_gait.studies.table import PHYSICS_SCHEMA, SCHEMA

from .study_helpers import ROOT, env

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

#: Two walks of :data:`DURATION`: no push, and a lateral push the robot cannot take (falls in the
#: physics, at 1.36 s; the planner never knows of it). The rows are compared with the CLI's
#: walks of the same scenarios: the length is not the property (2 s: the fall well inside it).
DURATION = 2.0
TINY = f"""
[study]
name = "tiny-physics"
kind = "physics"
[scenario]
duration = {DURATION}
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 1.0
v = [0.1, 0.0]
[grid]
"push.magnitude" = [0.0, 1500.0]
[push]
start = 1.0
duration = 0.3
angle = -90.0
"""


def _cli_physics(scenario: dict, out) -> tuple[int, dict, dict]:
    """``centauro-gait walk --scenario S --out DIR --physics`` of one row's scenario (a child
    process): exit status, summary.json, sim_summary.json."""
    path = out / "scenario.toml"
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(_toml(scenario))
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(path)]
    cmd += ["--out", str(out / "walk"), "--physics", "--no-plots", "--quiet"]
    rc = subprocess.run(cmd, env=env(), capture_output=True, text=True, timeout=600).returncode
    summary = json.loads((out / "walk" / "summary.json").read_text())
    sim = json.loads((out / "walk" / "sim_summary.json").read_text())
    return rc, summary, sim


def _toml(sc: dict) -> str:
    """The scenario-file TOML of a row's scenario (duration, segments, pushes; no params)."""
    assert set(sc) <= {"duration", "segment", "push"}
    lines = [f"duration = {sc['duration']!r}"]
    for seg in sc["segment"]:
        lines += ["[[segment]]", f"start = {seg['start']!r}", f"v = {seg['v']!r}"]
    for p in sc.get("push", []):
        lines += ["[[push]]", f"start = {p['start']!r}", f"duration = {p['duration']!r}"]
        lines += [f"force = {p['force']!r}"]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def physics_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("physics")
    res = run_study(study_from_text(TINY), out=out, workers=2, progress=False)
    return res, pq.read_table(res.path)


def test_physics_rows_are_the_cli_walks(physics_table, tmp_path):
    res, table = physics_table
    assert res.computed == table.num_rows == 2 and not res.lost
    assert table.schema.metadata[b"kind"] == b"physics"
    assert set(SCHEMA.names) | set(PHYSICS_SCHEMA.names) <= set(table.column_names)
    rows = table.to_pylist()
    quiet, pushed = rows
    assert quiet["exit_class"] == "ok" and quiet["survived"] and not quiet["sim_fell"]
    assert pushed["exit_class"] == "fall" and pushed["sim_fell"] and not pushed["survived"]
    assert 1.0 <= pushed["fall_time"] < DURATION and pushed["reason"]
    for i, row in enumerate(rows):
        rc, summary, sim = _cli_physics(json.loads(row["scenario"]), tmp_path / str(i))
        assert rc == (3 if row["sim_fell"] else 0)
        assert sim["falls"] == row["sim_fell"]
        if row["sim_fell"]:
            assert sim["fall"]["t"] == pytest.approx(row["fall_time"], abs=1e-9)
            assert sim["fall"]["reason"] == row["reason"]
        assert sim["tilt_max_deg"] == pytest.approx(row["tilt_max_deg"], rel=1e-9)
        assert sim["tilt_error_max_deg"] == pytest.approx(row["tilt_error_max_deg"], rel=1e-9)
        assert sim["slip_max"] == pytest.approx(row["slip_max"], rel=1e-9)
        assert sim["sliding_max"] == pytest.approx(row["sliding_max"], rel=1e-9)
        assert sim["com_err_max"] == pytest.approx(row["com_err_max"], rel=1e-9)
        assert sim["duration_simulated"] == pytest.approx(row["sim_time"] - 1e-3, abs=1e-9)
        # height drop from the files: simulated base z (sim.npz) below the IK's (joints.npz),
        # the offset of the first tick removed
        z_sim = np.load(tmp_path / str(i) / "walk" / "sim.npz")["base_pos"][:, 2]
        z_ik = np.load(tmp_path / str(i) / "walk" / "joints.npz")["q"][: len(z_sim), 2]
        drop = max(0.0, float(np.max(z_ik + (z_sim[0] - z_ik[0]) - z_sim)))
        assert row["base_height_drop_max"] == pytest.approx(drop, rel=1e-9, abs=1e-12)
        fig = summary["figures"]  # the walk's figures on the measured CoM, as in the row
        assert fig["knots"] == row["knots"]
        assert max(s["abs_error"] for s in fig["tracking"]) == pytest.approx(
            row["tracking_error"], rel=1e-9
        )
        for key in ("min_zmp_margin_square_hull", "min_zmp_margin_point_polygon"):
            assert fig[key] == pytest.approx(row[key], rel=1e-9)
        assert row["tick_median_ms"] > 0 and row["wall_per_simulated"] > 0


def test_physics_example_is_small_and_valid():
    study = load_study(ROOT / "examples" / "studies" / "physics.toml")
    assert study.kind == "physics" and len(study.cases) <= 8
    assert all(c.scenario["duration"] <= 5.0 for c in study.cases)
    # every walk carries its push into the scenario (the planner is never told: the closed loop)
    assert all(c.push is not None and c.scenario["push"] for c in study.cases)

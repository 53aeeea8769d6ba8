"""A physics_push study: the push bisection with closed-loop MuJoCo probes, checked against
``walk --physics`` runs of the same pushes in child processes (the bracket's verdicts are the
closed loop's: exit 0 below the bound, exit 3 above it), and the named gait instant against
the stance flags of that run's ``joints.npz``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from centauro_gait.exceptions import ScenarioError
from centauro_gait.studies.study import load_study, study_from_text

from .study_helpers import ROOT, env

#: One search: the mid-swing instant of the first lift-off after :data:`AFTER` (the walk
#: command starts then; the first lift-off is at 3.15 s, T = 3 s), pushed in -y; two probes
#: (800 N, then 400 N); each probe walks 0.7 s after the push ends. The undisturbed walk that
#: reads the instant walks AFTER + T + 1 s.
AFTER = 1.0
TINY = f"""
[study]
name = "tiny-physics-push"
kind = "physics_push"
[scenario]
duration = 10.0
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 1.0
v = [0.1, 0.0]
[push]
instants = ["mid-swing"]
instants_after = {AFTER}
directions = [270.0]
duration = 0.3
cap = 800.0
resolution = 400.0
probes = 1
settle = 0.7
"""


def _walk_physics(toml: str, out) -> int:
    """``centauro-gait walk --scenario S --out DIR --physics`` in a child process; its exit."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scenario.toml"
    path.write_text(toml)
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(path)]
    cmd += ["--out", str(out / "walk"), "--physics", "--no-plots", "--quiet"]
    return subprocess.run(cmd, env=env(), capture_output=True, text=True, timeout=900).returncode


def _pushed(start: float, force_y: float, end: float) -> str:
    """The study's base walk cut at ``end`` with a 0.3 s push of ``force_y`` N along y, written
    here from the study's inputs (not from the table's scenario)."""
    return (
        f"duration = {end!r}\n"
        "[[segment]]\nstart = 0.0\nv = [0.0, 0.0]\n[[segment]]\nstart = 1.0\nv = [0.1, 0.0]\n"
        f"[[push]]\nstart = {start!r}\nduration = 0.3\nforce = [0.0, {force_y!r}]\n"
    )


@pytest.fixture(scope="module")
def tiny_table(tmp_path_factory):
    pytest.importorskip("mujoco")
    pytest.importorskip("pinocchio")
    from centauro_gait.studies.execute import run_study

    out = tmp_path_factory.mktemp("physics_push")
    res = run_study(study_from_text(TINY), out=out, workers=1, progress=False)
    return res, pq.read_table(res.path).to_pylist()


def test_bisection_bracket_is_the_closed_loop_verdict(tiny_table, tmp_path):
    from centauro_gait.studies.figures import push_map

    res, rows = tiny_table
    assert not res.lost and res.computed == len(rows) == 3  # the undisturbed walk + 2 probes
    ref, *probes = rows
    assert ref["search"] is None and ref["push_magnitude"] is None and ref["survived"]
    instants = json.loads(ref["gait_instants"])
    assert [p["round"] for p in probes] == [0, 1]
    assert [p["push_magnitude"] for p in probes] == [800.0, 400.0]
    assert all(p["gait_instant"] == "mid-swing" for p in probes)
    assert all(p["push_start"] == instants["mid-swing"] for p in probes)
    (entry,) = push_map(rows, 800.0)
    lo, hi = entry["largest"], entry["failed"]
    # the search must have seen both verdicts, else the check below says nothing
    assert lo > 0 and hi is not None and lo < hi, entry
    t0 = instants["mid-swing"]
    end = t0 + 0.3 + 0.7
    assert all(p["duration"] == pytest.approx(end) for p in probes)
    rc_lo = _walk_physics(_pushed(t0, -lo, end), tmp_path / "below")
    rc_hi = _walk_physics(_pushed(t0, -hi, end), tmp_path / "above")
    assert (rc_lo, rc_hi) == (0, 3)
    # the instant: the middle of the swing in the stance flags of the run that survived (the
    # push is unknown to the planner, whose gait runs on time: the flags are the undisturbed)
    J = np.load(tmp_path / "below" / "walk" / "joints.npz")
    t, st = J["t"], J["stance"].astype(bool)
    i = int(round(t0 / (t[1] - t[0])))
    (leg,) = np.flatnonzero(~st[i])
    lifted = t[np.flatnonzero(st[:i, leg])[-1] + 1]
    landed = t[i + np.flatnonzero(st[i:, leg])[0]]
    assert AFTER < lifted < t0 and t0 == pytest.approx(0.5 * (lifted + landed), abs=1e-3)
    assert np.all(st[np.searchsorted(t, AFTER) : np.searchsorted(t, lifted) - 1])


def test_resume_reuses_the_undisturbed_walk_and_the_probes(tiny_table):
    from centauro_gait.studies.execute import run_study

    res, rows = tiny_table
    again = run_study(
        study_from_text(TINY), out=res.path.parent, workers=1, resume=True, progress=False
    )
    assert again.computed == 0 and again.reused == len(rows) == again.rows


def test_physics_push_example_is_valid():
    study = load_study(ROOT / "examples" / "studies" / "physics_push.toml")
    assert study.kind == "physics_push" and {c.planner for c in study.cases} == {"joint", "fixed"}
    s = study.search
    assert s.instants == ("four-stance", "lift-off", "mid-swing") and s.speed_tol is None
    assert sorted(s.directions) == [0.0, 90.0, 180.0, 270.0] and s.duration == 0.3


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (('kind = "physics_push"', 'kind = "push"'), "named instants"),
        (("settle = 0.7", "settle = 0.7\nspeed_tol = 0.3"), "speed_tol"),
        (('"mid-swing"]', '"mid-stance"]'), "'mid-stance' is not one of"),
        ((f"instants_after = {AFTER}\n", ""), "instants_after"),
        ((f"instants_after = {AFTER}", "instants_after = -1.0"), "instants_after must be >= 0"),
    ],
)
def test_bad_physics_push_files_are_refused(change, words):
    with pytest.raises(ScenarioError, match=words):
        study_from_text(TINY.replace(*change))

"""runs.manifest: the manifest in summary.json, the checks of ik/simulate, set_aside, the lock."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest

from centauro_gait.exceptions import RunFileError
from centauro_gait.planning.params import Params
from centauro_gait.runs import manifest
from centauro_gait.runs.joints import read_joints, write_joints
from centauro_gait.runs.summary import RunSummary, write_summary
from centauro_gait.runs.trajectory import write_trajectory
from centauro_gait.wholebody.scripted_crawl import scripted_crawl
from conftest import fake_joints  # noqa: E402


def _run_dir(d, duration: float = 0.5):
    """trajectory.npz + summary.json as a walk writes them (trajectory first)."""
    write_trajectory(d, scripted_crawl(duration=duration))
    write_summary(d, RunSummary(params=Params().to_dict()))
    return json.loads((d / "summary.json").read_text())["run"]


def test_new_summary_gets_a_run_with_the_trajectory_hash(tmp_path):
    run = _run_dir(tmp_path)
    assert len(run["id"]) == 32 and int(run["id"], 16) >= 0
    assert run["created"].endswith("+00:00")  # UTC
    digest = hashlib.sha256((tmp_path / "trajectory.npz").read_bytes()).hexdigest()
    assert run["files"] == {"trajectory.npz": digest}  # independent hash of the bytes
    assert _run_dir(tmp_path)["id"] != run["id"]  # every walk is a new run


def test_derived_files_join_the_run(tmp_path):
    run = _run_dir(tmp_path)
    write_joints(tmp_path, fake_joints(run["id"]), csv=True)
    manifest.add_files(tmp_path, run["id"], ["joints.npz", "joints.csv"])
    assert read_joints(tmp_path).run_id == run["id"]
    man = manifest.check_files(
        tmp_path, ["trajectory.npz", "joints.npz"], derived={"joints.npz": run["id"]}
    )
    assert man.id == run["id"]
    for name in ("joints.npz", "joints.csv", "trajectory.npz"):
        assert man.files[name] == hashlib.sha256((tmp_path / name).read_bytes()).hexdigest()


def test_checks_refuse_files_of_another_run(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    run_a = _run_dir(a, 0.5)
    _run_dir(b, 0.6)
    write_joints(a, fake_joints(run_a["id"]))
    manifest.add_files(a, run_a["id"], ["joints.npz"])
    # a trajectory of another run beside a's summary
    (a / "trajectory.npz").write_bytes((b / "trajectory.npz").read_bytes())
    with pytest.raises(RunFileError, match="sha256 differs") as info:
        manifest.check_files(a, ["trajectory.npz"])
    assert info.value.path == a / "trajectory.npz"
    # joints derived from another run
    with pytest.raises(RunFileError, match="derived from run 0+1") as info:
        manifest.check_files(a, ["joints.npz"], derived={"joints.npz": "0" * 31 + "1"})
    assert info.value.path == a / "joints.npz"
    # a file that is not in the manifest
    with pytest.raises(RunFileError, match="not in the manifest"):
        manifest.check_files(b, ["joints.npz"])
    # a summary of an older version (no manifest)
    data = json.loads((b / "summary.json").read_text())
    del data["run"]
    (b / "summary.json").write_text(json.dumps(data))
    with pytest.raises(RunFileError, match="no run manifest") as info:
        manifest.check_files(b, ["trajectory.npz"])
    assert info.value.path == b / "summary.json"


def test_add_files_refuses_a_replaced_run(tmp_path):
    run = _run_dir(tmp_path)
    _run_dir(tmp_path)  # walked again meanwhile
    with pytest.raises(RunFileError, match=f"not run {run['id']}"):
        manifest.add_files(tmp_path, run["id"], ["trajectory.npz"])


def test_set_aside_moves_the_library_files_only(tmp_path):
    for name in (*manifest.LIBRARY_FILES, "notes.txt", "my.png"):
        (tmp_path / name).write_text(name)
    (tmp_path / ".joints.npz.abc.tmp").write_text("half")
    assert manifest.set_aside(tmp_path, "ik") == list(manifest.IK_FILES + manifest.SIM_FILES)
    left = sorted(p.name for p in tmp_path.iterdir() if p.is_file())
    assert left == sorted(["notes.txt", "my.png", *manifest.WALK_FILES])
    moved = sorted(p.name for p in (tmp_path / ".previous").iterdir())
    assert moved == sorted(manifest.IK_FILES + manifest.SIM_FILES)
    assert manifest.set_aside(tmp_path, "walk") == list(manifest.WALK_FILES)
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["my.png", "notes.txt"]
    assert (tmp_path / ".previous" / "trajectory.npz").read_text() == "trajectory.npz"


def test_library_files_list_what_the_plots_write(tmp_path):
    import inspect

    from centauro_gait.physics.sim import SIM_FILES
    from centauro_gait.plots import robot as animation
    from centauro_gait.plots.walk import plot_walk
    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.output import write_walk
    from centauro_gait.walk.runner import run_scenario

    write_walk(run_scenario(Scenario("plots", 0.5, (Segment(0.0, (0.05, 0.0)),))), tmp_path)
    written = {p.name for p in plot_walk(tmp_path)}
    written |= {p.name for p in tmp_path.iterdir()}
    for fn in (animation.write_animation, animation.write_snapshots):
        written.add(inspect.signature(fn).parameters["filename"].default)
    written |= set(SIM_FILES.values())
    assert written <= set(manifest.LIBRARY_FILES)


# ------------------------------------------------------------------------------ the lock


def test_lock_is_exclusive_and_released(tmp_path):
    with manifest.run_lock(tmp_path) as path:
        assert path.read_text().strip() == str(os.getpid())
        with pytest.raises(RunFileError, match=f"held by pid {os.getpid()}"):
            with manifest.run_lock(tmp_path):
                pass
    assert not path.exists()
    with manifest.run_lock(tmp_path):  # free again
        pass


def test_lock_of_a_live_pid_refuses(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / ".lock").write_text(f"{child.pid}\n")
        with pytest.raises(RunFileError, match=f"held by pid {child.pid}"):
            with manifest.run_lock(tmp_path):
                pass
        assert (tmp_path / ".lock").read_text().strip() == str(child.pid)  # left alone
    finally:
        child.kill()
        child.wait()


def test_stale_lock_of_a_dead_pid_is_taken_over(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    (tmp_path / ".lock").write_text(f"{child.pid}\n")
    with manifest.run_lock(tmp_path) as path:
        assert path.read_text().strip() == str(os.getpid())
    assert not path.exists()


def test_empty_lock_of_a_dead_creator_is_taken_over(tmp_path):
    (tmp_path / ".lock").write_text("")  # a writer killed between creating and writing it
    with manifest.run_lock(tmp_path) as path:
        assert path.read_text().strip() == str(os.getpid())


def test_previous_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "trajectory.npz").write_text("old")
    (tmp_path / ".previous").write_text("mine")
    with pytest.raises(RunFileError, match="must be a directory") as info:
        manifest.set_aside(tmp_path, "walk")
    assert info.value.path == tmp_path / ".previous"
    assert (tmp_path / "trajectory.npz").read_text() == "old"

"""The run files' formats (runs/): round trips, optional keys, and every refusal of the readers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from centauro_gait.cli import main
from centauro_gait.exceptions import ParameterError, RunFileError
from centauro_gait.planning.params import Params
from centauro_gait.runs import joints as jfmt
from centauro_gait.runs import summary as sfmt
from centauro_gait.runs import trajectory as tfmt
from centauro_gait.runs.joints import JointTrajectory, read_joints, write_joints
from centauro_gait.runs.summary import RunSummary, read_params, read_summary, write_summary
from centauro_gait.runs.trajectory import ExecutedTrajectory, read_trajectory, write_trajectory
from centauro_gait.scenario import Push, Scenario, Segment
from centauro_gait.walk.output import write_walk
from centauro_gait.walk.runner import run_scenario
from centauro_gait.wholebody.scripted_crawl import scripted_crawl


@pytest.fixture(scope="module")
def walk():
    sc = Scenario("files", 2.0, (Segment(0.0, (0.05, 0.0)),), (Push(1.0, 0.2, (10.0, 0.0)),))
    return run_scenario(sc)


def _joints(n: int = 5) -> JointTrajectory:
    rng = np.random.default_rng(0)
    return JointTrajectory(
        t=np.arange(n) * 1e-3,
        q=rng.normal(size=(n, 9)),
        v=rng.normal(size=(n, 8)),
        joint_names=("root_joint", "a", "b"),
        com_ref=rng.normal(size=(n, 3)),
        feet_ref=rng.normal(size=(n, 4, 3)),
        com=rng.normal(size=(n, 3)),
        feet=rng.normal(size=(n, 4, 3)),
        stance=rng.random((n, 4)) > 0.3,
        knee_distance=rng.random((n, 4)),
        step_time=rng.random(n),
    )


def test_walk_round_trip(tmp_path, walk):
    summ = write_walk(walk, tmp_path)
    assert isinstance(walk, ExecutedTrajectory)
    with np.load(tmp_path / "trajectory.npz") as z:
        # every key but zmp_shift, which only a swing-leg-model walk has
        # (tests/physics/test_zmp_shift_file.py)
        assert set(z.files) == (set(tfmt.SCHEMA) - {"zmp_shift"}) | {"format_version"}
        assert int(z["format_version"]) == tfmt.FORMAT_VERSION
    back = read_trajectory(tmp_path)
    for k, arr in walk.arrays().items():
        np.testing.assert_array_equal(getattr(back, k), arr, err_msg=k)
    assert back.dt == walk.dt and back.t_end == pytest.approx(walk.t_end)
    assert back.mpc_time is not None and np.all(back.mpc_time > 0)  # measured, not zeros
    js = read_summary(tmp_path)
    assert js.scenario == "files" and js.to_dict()["planner"] == "joint"
    assert json.loads((tmp_path / "summary.json").read_text())["format_version"] == 1
    assert read_params(tmp_path) == walk.params
    assert summ["n_variables"] == walk.n_variables > 0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp left


def test_scripted_crawl_leaves_the_mpc_keys_out(tmp_path):
    """No stand-in values: what the crawl does not define is absent from the file."""
    traj = scripted_crawl(duration=1.0)
    write_trajectory(tmp_path, traj)
    with np.load(tmp_path / "trajectory.npz") as z:
        for k in ("v_ref", "mpc_time", "footholds", "recovered", "slack"):
            assert k not in z.files
    back = read_trajectory(tmp_path)
    assert back.v_ref is None and back.mpc_time is None
    np.testing.assert_array_equal(back.zmp, traj.com - traj.com_acc / Params().omega ** 2)


def test_joints_round_trip(tmp_path):
    j = _joints()
    assert write_joints(tmp_path, j) == {"npz": tmp_path / "joints.npz"}  # csv on request
    assert not (tmp_path / "joints.csv").exists()
    files = write_joints(tmp_path, j, csv=True)
    assert files == {"npz": tmp_path / "joints.npz", "csv": tmp_path / "joints.csv"}
    back = read_joints(tmp_path)
    assert back.joint_names == j.joint_names and back.stance.dtype == bool
    np.testing.assert_array_equal(back.q, j.q)
    header = (tmp_path / "joints.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", *jfmt.BASE_COLUMNS, "a", "b"]


def test_writer_refuses_a_bad_trajectory(tmp_path):
    traj = scripted_crawl(duration=1.0)
    bad = ExecutedTrajectory(**{**traj.__dict__, "com": traj.com[:, :1]})
    with pytest.raises(ParameterError, match="com"):
        write_trajectory(tmp_path, bad)
    assert not (tmp_path / "trajectory.npz").exists()


# ---------------------------------------------------------------- refusals of the npz readers


def _trajectory_arrays() -> dict:
    traj = scripted_crawl(duration=1.0)
    return {**traj.arrays(), "dt": np.array(traj.dt), "format_version": np.array(1)}


def _joints_arrays() -> dict:
    return {**_joints().joint_arrays(), "format_version": np.array(1)}


def _corrupt(d, name: str, arrays: dict, how: str) -> None:
    path = d / name
    a = dict(arrays)
    if how == "missing":
        return
    if how == "truncated":
        np.savez(path, **a)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif how == "not npz":
        path.write_text("t,com\n0,1\n")
    elif how == "npy":
        with open(path, "wb") as f:
            np.save(f, np.zeros(3))
    elif how == "missing key":
        a.pop("t")
        np.savez(path, **a)
    elif how == "wrong shape":
        key = "com"
        a[key] = a[key][:, :1] if a[key].shape[-1] != 1 else a[key]
        np.savez(path, **a)
    elif how == "no version":
        a.pop("format_version")
        np.savez(path, **a)
    elif how == "other version":
        a["format_version"] = np.array(2)
        np.savez(path, **a)
    else:
        raise AssertionError(how)


HOWS = (
    "missing",
    "truncated",
    "not npz",
    "npy",
    "missing key",
    "wrong shape",
    "no version",
    "other version",
)
MATCH = {
    "missing": "not found",
    "truncated": "truncated or corrupt",
    "not npz": "no zip header",
    "npy": "not an .npz",
    "missing key": "missing key",
    "wrong shape": "shape",
    "no version": "format_version",
    "other version": "format_version 2",
}


@pytest.mark.parametrize("how", HOWS)
@pytest.mark.parametrize("fmt", ("trajectory", "joints"))
def test_npz_readers_refuse(tmp_path, fmt, how):
    if fmt == "trajectory":
        name, arrays, read = "trajectory.npz", _trajectory_arrays(), read_trajectory
    else:
        name, arrays, read = "joints.npz", _joints_arrays(), read_joints
    _corrupt(tmp_path, name, arrays, how)
    with pytest.raises(RunFileError, match=MATCH[how]) as info:
        read(tmp_path)
    assert info.value.path == tmp_path / name
    assert name in str(info.value)
    assert not isinstance(info.value, ParameterError)  # a file error, not a parameter error


def test_trajectory_reader_refuses_non_increasing_times(tmp_path):
    a = _trajectory_arrays()
    a["t"] = a["t"][::-1].copy()
    np.savez(tmp_path / "trajectory.npz", **a)
    with pytest.raises(RunFileError, match="strictly increasing"):
        read_trajectory(tmp_path)


def test_joints_reader_refuses_names_without_root_joint(tmp_path):
    a = _joints_arrays()
    a["joint_names"] = np.array(["a", "b", "c"])
    np.savez(tmp_path / "joints.npz", **a)
    with pytest.raises(RunFileError, match="root_joint"):
        read_joints(tmp_path)


# ----------------------------------------------------------------- refusals of summary.json


@pytest.mark.parametrize(
    "text, match",
    [
        (None, "not found"),
        ('{"format_version": 1, "params": {', "not valid JSON"),
        ("[1, 2]", "JSON object"),
        ('{"params": {}}', "format_version"),
        ('{"format_version": 7, "params": {}}', "format_version 7"),
        ('{"format_version": 1}', "params"),
        ('{"format_version": 1, "params": {"dt": -1.0}}', "invalid params"),
    ],
)
def test_summary_reader_refuses(tmp_path, text, match):
    if text is not None:
        (tmp_path / "summary.json").write_text(text)
    with pytest.raises(RunFileError, match=match) as info:
        read_params(tmp_path)
    assert info.value.path == tmp_path / "summary.json"


def test_summary_round_trip_keeps_extra_keys(tmp_path):
    s = RunSummary(params=Params().to_dict(), extra={"planner": "fixed", "partitions": [[0, "x"]]})
    write_summary(tmp_path, s)
    back = read_summary(tmp_path)
    assert back.extra == {"planner": "fixed", "partitions": [[0, "x"]]}
    assert set(back.to_dict()) == set(sfmt.SCHEMA) | {"planner", "partitions"}


# ------------------------------------------------------------------------------ CLI


@pytest.mark.parametrize("command, name", [("ik", "trajectory.npz"), ("simulate", "joints.npz")])
@pytest.mark.parametrize("how", ("missing", "truncated", "no version"))
def test_cli_names_the_bad_file(tmp_path, capsys, command, name, how):
    arrays = _trajectory_arrays() if name == "trajectory.npz" else _joints_arrays()
    _corrupt(tmp_path, name, arrays, how)
    assert main([command, str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and "Traceback" not in err[0]

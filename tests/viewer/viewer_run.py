"""A small run directory for the viewer tests, written with the library's own writers, and
the fixtures of the viewer tests (imported by each test module: a ``conftest.py`` here would
shadow the ``conftest`` that other test directories import by name).

A 3 s scripted crawl (``trajectory.npz`` and ``summary.json`` with its manifest) and a
``joints.npz`` of the same run at 100 Hz whose base follows the planned CoM and whose hip
pitches swing (no IK: the viewer only needs configurations, the IK has its own tests).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("meshcat", reason="the viewer needs meshcat (extra [viewer])")
pytest.importorskip("pinocchio", reason="the viewer needs pinocchio (extra [robot])")

from centauro_gait.planning.params import Params  # noqa: E402
from centauro_gait.runs.joints import JointTrajectory, write_joints  # noqa: E402
from centauro_gait.runs.manifest import add_files, read_manifest  # noqa: E402
from centauro_gait.runs.summary import RunSummary, write_summary  # noqa: E402
from centauro_gait.runs.trajectory import write_trajectory  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402
from centauro_gait.wholebody.scripted_crawl import scripted_crawl  # noqa: E402

DURATION = 3.0  # s
RATE = 100.0  # Hz


def synthetic_joints(traj, run_id: str) -> JointTrajectory:
    """Configurations at RATE: base on the planned CoM, hip pitches swinging ±0.3 rad."""
    robot = load_robot()
    t = np.arange(0.0, traj.t_end, 1.0 / RATE)
    n = len(t)
    q = np.tile(robot.q_homing, (n, 1))
    q[:, 0] = np.interp(t, traj.t, traj.com[:, 0])
    q[:, 1] = np.interp(t, traj.t, traj.com[:, 1])
    q[:, 2] = 0.9
    for k, leg in enumerate(("1", "2", "3", "4")):
        q[:, robot.joint_q_index(f"hip_pitch_{leg}")] += 0.3 * np.sin(2 * np.pi * t / 1.5 + k)
    com = np.column_stack([q[:, 0], q[:, 1], np.full(n, 0.85)])
    z = np.zeros
    return JointTrajectory(
        t=t, q=q, v=z((n, robot.nv)), joint_names=("root_joint", *robot.joint_names),
        com_ref=com, feet_ref=z((n, 4, 3)), com=com, feet=z((n, 4, 3)),
        stance=np.ones((n, 4), bool), knee_distance=z((n, 4)), step_time=z(n), run_id=run_id,
    )  # fmt: skip


def write_run(d):
    """Write the synthetic run into the directory ``d``; return ``d``."""
    traj = scripted_crawl(duration=DURATION, v=(0.1, 0.0), sway=0.02)
    write_trajectory(d, traj)
    write_summary(d, RunSummary(params=Params().to_dict()))
    run = read_manifest(d)
    write_joints(d, synthetic_joints(traj, run.id))
    add_files(d, run.id, ["joints.npz", "joints.csv"])
    return d


def write_sim_file(d, n_fell: int | None = None):
    """A ``sim.npz`` of the run in ``d``: the joints' configurations, the base dropped by
    5 cm (so that it differs from ``joints.npz``), cut after ``n_fell`` samples if given."""
    from centauro_gait.runs.joints import read_joints
    from centauro_gait.runs.sim import SimFile, write_sim

    j = read_joints(d)
    n = j.n_samples if n_fell is None else n_fell
    q = j.q[:n].copy()
    q[:, 2] -= 0.05
    z = np.zeros
    nan = np.full((n, 4, 3), np.nan)
    sim = SimFile(
        t=j.t[:n], base_pos=q[:, :3], base_quat=q[:, 3:7], com=j.com[:n] - [0, 0, 0.05],
        contact_forces=z((n, 4, 3)), contact=np.ones((n, 4), bool), q=q, contact_pos=nan,
        wheel_pos=z((n, 4, 3)), tau=z((n, len(j.joint_names) - 1)), cop=z((n, 2)),
        com_ref=j.com_ref[:n], slide_vel=z((n, 4, 3)), run_id=j.run_id,
    )  # fmt: skip
    write_sim(d, sim, {"duration_simulated": float(j.t[n - 1])})
    return d


_CACHE: dict[str, object] = {}


def _once(name: str, make):
    """``make()`` the first time ``name`` is asked for in this session, its value after."""
    if name not in _CACHE:
        _CACHE[name] = make()
    return _CACHE[name]


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory):
    """A small run directory (trajectory, summary, joints) shared by the viewer tests."""
    return _once("run_dir", lambda: write_run(tmp_path_factory.mktemp("viewer_run")))


@pytest.fixture(scope="session")
def recorded(run_dir):
    """(MeshCat commands, view data) of the run, drawn without a server."""
    from centauro_gait.viewer.export import record_walk

    return _once("recorded", lambda: record_walk(run_dir))


@pytest.fixture(scope="session")
def html(run_dir, tmp_path_factory):
    """The HTML of the run, written by ``write_html`` into a directory of its own."""
    from centauro_gait.viewer.export import write_html

    return _once(
        "html", lambda: write_html(run_dir, tmp_path_factory.mktemp("viewer_html") / "walk.html")
    )

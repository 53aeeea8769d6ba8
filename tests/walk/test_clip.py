"""A command outside the envelope: clipped with a warning, command and reference both stored.

The written files are read back with numpy / json directly (not with the library's readers),
and the tracking error is recomputed from the stored velocities.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from centauro_gait import Params
from centauro_gait.scenario import Scenario, Segment
from centauro_gait.walk.output import write_walk
from centauro_gait.walk.runner import run_scenario


def _walk(tmp_path, segments, duration):
    sc = Scenario("clip", duration, tuple(Segment(s, v) for s, v in segments))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = run_scenario(sc)
        summary = write_walk(traj, tmp_path)
    assert traj.fall is None
    mine = [w for w in caught if "outside the envelope" in str(w.message)]
    npz = np.load(tmp_path / "trajectory.npz")
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    return mine, {k: npz[k] for k in npz.files}, summary, on_disk


def test_clipped_command_warns_once_per_segment_and_stores_both(tmp_path):
    vmax = Params().v_max
    segs = [(0.0, (0.0, 0.0)), (1.0, (1.0, 0.0)), (3.0, (0.0, -0.5))]
    caught, a, summary, on_disk = _walk(tmp_path, segs, 5.0)

    # one warning per clipped segment (not per knot), naming start, command and clipped value
    assert len(caught) == 2, [str(w.message) for w in caught]
    assert all(w.category is UserWarning for w in caught)
    m1, m2 = (str(w.message) for w in caught)
    assert "1 s" in m1 and "[1, 0]" in m1 and f"[{vmax[0]:g}, 0]" in m1
    assert "3 s" in m2 and "[0, -0.5]" in m2 and f"[0, {-vmax[1]:g}]" in m2
    assert on_disk["clipped"] == [
        {"start": 1.0, "cmd": [1.0, 0.0, 0.0], "v_ref": [vmax[0], 0.0]},
        {"start": 3.0, "cmd": [0.0, -0.5, 0.0], "v_ref": [0.0, -vmax[1]]},
    ]

    t, cmd, v_ref = a["t"], a["cmd"], a["v_ref"]
    assert cmd.shape == (len(t), 3) and v_ref.shape == (len(t), 2)
    fwd = (t >= 1.0 - 1e-9) & (t < 3.0 - 1e-9)
    np.testing.assert_array_equal(cmd[fwd], np.tile([1.0, 0.0, 0.0], (fwd.sum(), 1)))
    assert Params().max_speed((1.0, 0.0)) == vmax[0]  # the envelope forward is the v_max cap
    np.testing.assert_array_equal(v_ref[fwd], np.tile([0.2, 0.0], (fwd.sum(), 1)))
    side = t >= 3.0 - 1e-9
    np.testing.assert_array_equal(cmd[side], np.tile([0.0, -0.5, 0.0], (side.sum(), 1)))
    np.testing.assert_array_equal(v_ref[side], np.tile([0.0, -vmax[1]], (side.sum(), 1)))
    np.testing.assert_array_equal(cmd[:, 2], 0.0)

    # tracking of the forward segment: against the clipped 0.2 m/s, from the stored velocities
    tr = next(s for s in summary["figures"]["tracking"] if s["start"] == 1.0)
    second_half = (t >= 2.0 - 1e-9) & (t < 3.0 - 1e-9)
    mean = a["com_vel"][second_half].mean(axis=0)
    assert tr["cmd"] == [1.0, 0.0] and tr["v_ref"] == pytest.approx([0.2, 0.0])
    assert tr["abs_error"] == pytest.approx(np.linalg.norm(mean - [0.2, 0.0]), abs=1e-12)
    assert tr["rel_error"] == pytest.approx(np.linalg.norm(mean - [0.2, 0.0]) / 0.2, abs=1e-12)
    assert abs(tr["abs_error"] - np.linalg.norm(mean - [1.0, 0.0])) > 0.1  # not vs the command


def test_command_inside_the_envelope_does_not_warn(tmp_path):
    caught, a, summary, on_disk = _walk(tmp_path, [(0.0, (0.0, 0.0)), (1.0, (0.1, 0.05))], 3.0)
    assert caught == []
    assert on_disk["clipped"] == []
    np.testing.assert_array_equal(a["cmd"][:, :2], a["v_ref"])
    np.testing.assert_array_equal(a["cmd"][:, 2], 0.0)
    tr = summary["figures"]["tracking"][-1]
    assert tr["cmd"] == tr["v_ref"] == [0.1, 0.05]


def test_diagonal_command_is_scaled_onto_the_envelope_along_its_direction(tmp_path):
    p = Params()
    cmd = np.array([0.5, 0.4])
    vmax = p.max_speed(cmd)
    caught, a, summary, on_disk = _walk(tmp_path, [(0.0, (0.0, 0.0)), (1.0, tuple(cmd))], 3.0)
    assert len(caught) == 1
    walk = a["t"] >= 1.0 - 1e-9
    ref = a["v_ref"][walk]
    np.testing.assert_allclose(ref, np.tile(cmd * vmax / np.linalg.norm(cmd), (walk.sum(), 1)))
    # the direction is kept (not clipped per axis), the speed is the envelope's there
    np.testing.assert_allclose(np.linalg.norm(ref, axis=1), vmax)
    assert abs(ref[0, 0] * cmd[1] - ref[0, 1] * cmd[0]) < 1e-12
    assert vmax < np.hypot(*p.v_max)
    np.testing.assert_allclose(on_disk["clipped"][0]["v_ref"], ref[0])

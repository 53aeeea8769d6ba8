"""What the viewer draws, without a browser: frames, markers, the HTML's content."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest
import viewer_run  # the run directory and the fixtures of the viewer tests

from centauro_gait.exceptions import ParameterError, RunFileError
from centauro_gait.runs.trajectory import read_trajectory
from centauro_gait.viewer.animation import (
    frame_indices,
    load_view,
    support_polygons,
)
from centauro_gait.viewer.export import html_of_commands, indexed_stl
from centauro_gait.viewer.scene import robot_models

html = viewer_run.html
recorded = viewer_run.recorded
run_dir = viewer_run.run_dir


def test_frame_indices_tick_at_fps_and_keep_both_ends():
    t = np.arange(0.0, 3.0 + 1e-9, 1e-3)
    idx = frame_indices(t, 10.0)
    assert idx[0] == 0 and idx[-1] == len(t) - 1
    assert np.allclose(np.diff(t[idx]), 0.1, atol=1e-9)
    idx = frame_indices(t[:1], 10.0)  # one sample: one frame
    assert list(idx) == [0]


def test_support_polygons_hold_the_stance_feet_of_every_knot(run_dir):
    traj = read_trajectory(run_dir)
    polys = support_polygons(traj)
    assert len(polys) >= 4  # a crawl: several phases
    # the intervals tile the walk, in order
    assert polys[0].t_start == pytest.approx(traj.t[0])
    assert polys[-1].t_end == pytest.approx(traj.t_end)
    for a, b in zip(polys, polys[1:], strict=False):
        assert b.t_start == pytest.approx(a.t_end)
    for k in range(traj.n_knots):
        poly = next(p for p in polys if p.t_start <= traj.t[k] + 1e-9 < p.t_end)
        stance = traj.stance[k]
        assert {tuple(v) for v in np.round(poly.vertices, 9)} == {
            tuple(v) for v in np.round(traj.feet[k][stance], 9)
        }
        assert poly.swing == (int(np.flatnonzero(~stance)[0]) if (~stance).sum() == 1 else -1)
        # counter-clockwise: positive signed area
        x, y = poly.vertices.T
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def test_load_view_samples_joints_at_fps(run_dir):
    from centauro_gait.runs.joints import read_joints

    t = read_joints(run_dir).t
    data = load_view(run_dir, fps=5.0)
    assert data.n_frames == len(np.arange(t[0], t[-1], 0.2)) + 1  # the ticks and the last sample
    assert np.allclose(np.diff(data.times)[:-1], 0.2, atol=1e-9)
    assert data.times[-1] == t[-1]
    assert data.q.shape == (data.n_frames, 46)
    with pytest.raises(ParameterError, match="--fps"):
        load_view(run_dir, fps=0.5)


def test_stale_joints_file_is_refused(run_dir, tmp_path):
    other = viewer_run.write_run(
        tmp_path / "other"
    )  # a second run; copy its joints into a copy of ours
    d = tmp_path / "mixed"
    d.mkdir()
    for name in ("trajectory.npz", "summary.json"):
        (d / name).write_bytes((run_dir / name).read_bytes())
    (d / "joints.npz").write_bytes((other / "joints.npz").read_bytes())
    with pytest.raises(RunFileError, match="joints.npz: derived from run"):
        load_view(d)


def test_indexed_stl_keeps_the_triangles():
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]], "<f4")
    rec = np.zeros(2, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["v"] = tri
    raw = b"\0" * 80 + np.uint32(2).tobytes() + rec.tobytes()
    verts, faces = indexed_stl(raw)
    assert len(verts) == 4 and faces.shape == (2, 3)
    assert np.array_equal(verts[faces], tri)
    assert indexed_stl(raw[:-1]) is None  # not a binary STL: sent as it is


def test_html_holds_each_mesh_once_and_every_marker(recorded):
    import umsgpack  # meshcat's

    commands, data = recorded
    paths = [c["path"] for c in commands if c["type"] == "set_object"]
    assert sum(p.startswith("/meshcat/centauro/visuals/") for p in paths) == 45
    assert sum(p.startswith("/meshcat/walk/support/") for p in paths) == len(data.polygons)
    n_holds = sum(len(f) for f in data.footholds)
    assert n_holds > 4 and all(len(f) for f in data.footholds)  # legs stepped
    assert sum(p.startswith("/meshcat/walk/footholds/") for p in paths) == n_holds
    anim = next(c for c in commands if c["type"] == "set_animation")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert {"/meshcat/walk/com", "/meshcat/walk/zmp"} <= set(clips)
    n_keys = {len(tr["keys"]) for tr in clips["/meshcat/walk/com"]["tracks"]}
    assert n_keys == {data.n_frames}
    page, n_meshes = html_of_commands(commands)
    stl = [
        g.meshPath for g in robot_models()[1].geometryObjects if g.meshPath.lower().endswith(".stl")
    ]
    assert len(stl) == 43 and len(set(stl)) == 19  # of the 45 visual geometries (2 boxes)
    meshes = json.loads(re.search(r"var MESH_DATA = (\[.*?\]);\n", page).group(1))
    assert len(meshes) == n_meshes == len(set(stl))
    sizes = [len(base64.b64decode(m[0])) for m in meshes]
    assert len(set(sizes)) == len(sizes)  # no mesh twice
    sent = [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'run\("([^"]+)"\);', page)]
    assert len(sent) == len(commands)
    refs = [
        int(g["data"][len("@mesh:") :])
        for c in sent
        for g in c.get("object", {}).get("geometries", ())
        if isinstance(g.get("data"), str) and g["data"].startswith("@mesh:")
    ]
    assert len(refs) == len(stl) and set(refs) == set(range(n_meshes))  # each geometry, mesh
    assert html_of_commands(commands)[0] == page  # the commands were not changed


def test_write_html_is_atomic_and_small(html, recorded):
    assert html.size == html.path.stat().st_size < 6e6
    assert html.n_frames == recorded[1].n_frames
    assert sorted(p.name for p in html.path.parent.iterdir()) == ["walk.html"]  # no temporary


def test_animation_arrays_expand_to_the_same_keys(recorded):
    from centauro_gait.viewer.export import _compact_animation

    cmd = next(c for c in recorded[0] if c["type"] == "set_animation")
    arrays: list[str] = []
    small = _compact_animation(cmd, arrays, {})
    assert len(arrays) < 2 * sum(len(a["clip"]["tracks"]) for a in cmd["animations"])  # shared
    for big, an in zip(cmd["animations"], small["animations"], strict=True):
        for tr_big, tr in zip(big["clip"]["tracks"], an["clip"]["tracks"], strict=True):
            if "keys" in tr:  # booleans kept as keys
                assert tr == tr_big and tr["type"] == "boolean"
                continue
            times = np.frombuffer(base64.b64decode(arrays[tr["times"]]), "<f4")
            vals = np.frombuffer(base64.b64decode(arrays[tr["values"]]), "<f4")
            assert np.allclose(times, [k["time"] for k in tr_big["keys"]])
            want = np.array([k["value"] for k in tr_big["keys"]])
            assert np.allclose(vals.reshape(want.shape), want, atol=1e-6)


def test_source_sim_shows_the_simulated_robot(run_dir, tmp_path):
    d = tmp_path / "sim_run"
    d.mkdir()
    for p in run_dir.iterdir():
        (d / p.name).write_bytes(p.read_bytes())
    viewer_run.write_sim_file(d, n_fell=150)  # fell at 1.49 s
    joints, sim = load_view(d, "joints"), load_view(d, "sim")
    assert sim.source == "sim" and sim.times[-1] == pytest.approx(1.49)
    assert sim.n_frames == 16 and joints.n_frames == 31
    assert np.allclose(sim.q[:, 2], joints.q[: sim.n_frames, 2] - 0.05)
    assert np.allclose(sim.com[:, 2], joints.com[: sim.n_frames, 2] - 0.05)

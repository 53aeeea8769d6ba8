"""``summary.json`` ``waypoints`` of a path walk, checked on the written ``trajectory.npz``:
a waypoint is approached only while it is the follower's target (from the previous waypoint's
``reached_at`` on), so a path that starts on its last waypoint does not report a closest
approach of 0 for a waypoint it never got back to; ``walk`` says which waypoint was missed."""

from __future__ import annotations

import json

import numpy as np

from centauro_gait.cli import main

#: Out 0.5 m and back to the start: the 14 s end the walk before it has turned round.
PATH = "duration = 14.0\n[[waypoint]]\nx = 0.5\ny = 0.0\n[[waypoint]]\nx = 0.0\ny = 0.0\n"


def test_unreached_waypoint_is_reported_with_its_own_closest_approach(tmp_path, capsys):
    (tmp_path / "path.toml").write_text(PATH)
    out = tmp_path / "run"
    assert main(["walk", "--scenario", str(tmp_path / "path.toml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    wps = json.loads((out / "summary.json").read_text())["waypoints"]
    with np.load(out / "trajectory.npz") as z:
        t, com = z["t"], z["com"]
    first, back = wps
    assert first["reached_at"] is not None and back["reached_at"] is None
    dist = [np.hypot(com[:, 0] - w["x"], com[:, 1] - w["y"]) for w in wps]
    assert first["closest"] == np.min(dist[0]) <= 0.05
    after = t >= first["reached_at"] - 1e-9
    assert back["closest"] == np.min(dist[1][after])
    assert back["closest"] > 0.3 > np.min(dist[1])  # the start lies on it
    assert "waypoint 2 of 2 at (0.00, 0.00) m not reached" in printed
    assert "waypoint 1 of 2" not in printed

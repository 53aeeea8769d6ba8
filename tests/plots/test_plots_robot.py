"""snapshots.png and walk.gif of a short IK run: sizes, frames, and the ground drawing
(support polygon = shapely hull of the stance feet of joints.npz)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from shapely.geometry import MultiPoint, Polygon

pytest.importorskip("pinocchio")

from centauro_gait.plots import robot as pr  # noqa: E402
from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.scenario import Scenario, Segment  # noqa: E402
from centauro_gait.walk.output import write_walk  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402
from centauro_gait.wholebody.pipeline import run_ik_on_dir  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("ikrun")
    sc = Scenario("short", 4.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0))))
    write_walk(run_scenario(sc), d)
    run_ik_on_dir(d, progress=False)
    return d


def test_support_polygon_is_the_stance_feet_hull(run_dir):
    j = read_joints(run_dir)
    three = np.flatnonzero(j.stance.sum(axis=1) == 3)
    assert len(three) > 100  # the walk steps
    for i in [0, *three[:: max(1, len(three) // 20)]]:
        poly, color = pr.support_polygon(j, int(i))
        hull = MultiPoint([tuple(p[:2]) for p in j.feet_ref[i][j.stance[i]]]).convex_hull
        assert np.all(poly[:, 2] == 0.0)  # on the ground
        assert Polygon(poly[:, :2]).symmetric_difference(hull).area < 1e-12
        assert color not in pr.LEG_COLORS


def test_snapshots_and_gif_at_their_sizes(run_dir):
    written = pr.animate_run(run_dir, max_frames=5, n_snapshots=6, gif=False)
    assert set(written) == {"png"} and not (run_dir / "walk.gif").exists()
    with Image.open(written["png"]) as im:  # 2 rows of 3 large panels
        w, h = pr.SNAPSHOT_PANEL
        assert im.size == (round(3 * w * 100), round((2 * h + 0.9) * 100))
    written = pr.animate_run(run_dir, max_frames=5, n_snapshots=2)
    with Image.open(written["gif"]) as im:
        assert im.n_frames == 5 and im.size == (512, 432)


def test_snapshots_show_a_leg_swinging_when_one_is_near(run_dir):
    j = read_joints(run_dir)
    idx = pr._in_swing(j, np.array([0, len(j.t) // 2, len(j.t) - 1]))
    for i, moved in zip((0, len(j.t) // 2, len(j.t) - 1), idx, strict=True):
        near = ~j.stance.all(axis=1) & (np.abs(j.t - j.t[i]) <= 1.5)
        assert (not j.stance[moved].all()) == near.any()
        assert abs(j.t[moved] - j.t[i]) <= 1.5 + 1.0  # within reach (+ half a swing)


def test_a_snapshot_at_the_end_of_each_push(run_dir, tmp_path):
    import json
    import shutil

    d = tmp_path / "pushed"
    shutil.copytree(run_dir, d)
    summ = json.loads((d / "summary.json").read_text())
    summ["pushes"] = [{"start": 2.0, "duration": 0.3, "force": [0.0, -60.0]}]
    (d / "summary.json").write_text(json.dumps(summ))
    j = read_joints(d)
    idx = pr._with_pushes(d, j, np.array([0, 1000, 3000, len(j.t) - 1]))
    assert np.isclose(j.t[idx], 2.3).sum() == 1 and idx[0] == 0 and idx[-1] == len(j.t) - 1
    assert np.array_equal(pr._with_pushes(run_dir, j, idx), idx)  # no push: unchanged

"""plane.png and velocity.png, checked against the run files they are drawn from.

The reference geometry is computed here from ``trajectory.npz`` with shapely (convex hulls)
and plain loops over the stance flags (touch-downs), not with the plotting module's helpers.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from PIL import Image  # noqa: E402
from shapely.geometry import MultiPoint, Polygon  # noqa: E402

from centauro_gait.plots import walk as pw  # noqa: E402
from centauro_gait.runs.summary import read_summary  # noqa: E402
from centauro_gait.runs.trajectory import read_trajectory  # noqa: E402
from centauro_gait.scenario import Push, Scenario, Segment  # noqa: E402
from centauro_gait.walk.output import write_walk  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402

PUSHED = Scenario(
    "pushed",
    11.0,
    (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0))),
    (Push(8.0, 0.3, (0, -60)),),
)
TURNING = Scenario("turning", 8.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.05, 0.0), 0.1)))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for sc in (PUSHED, TURNING):
        d = tmp_path_factory.mktemp(sc.name)
        traj = run_scenario(sc)
        assert traj.fall is None
        write_walk(traj, d)
        out[sc.name] = d
    return out


def _figure(d):
    return pw.plane_figure(read_trajectory(d), list(read_summary(d).pushes))


def _expected_hulls(traj) -> list[Polygon]:
    """Convex hull (shapely) of the stance feet of every knot, distinct, with an area."""
    hulls: list[Polygon] = []
    for k in range(traj.n_knots):
        h = MultiPoint([tuple(p) for p in traj.feet[k][traj.stance[k]]]).convex_hull
        if h.geom_type == "Polygon" and not any(
            h.symmetric_difference(g).area < 1e-12 for g in hulls
        ):
            hulls.append(h)
    return hulls


@pytest.mark.parametrize("name", ["pushed", "turning"])
def test_polygons_are_the_stance_feet_hulls(runs, name):
    d = runs[name]
    traj = read_trajectory(d)
    fig = _figure(d)
    drawn = [Polygon(p.get_xy()) for p in fig.axes[0].patches if p.get_gid() == "support"]
    expected = _expected_hulls(traj)
    assert len(expected) > 5
    for g in drawn:  # every polygon drawn is the hull of some knot's stance feet
        assert min(g.symmetric_difference(h).area for h in expected) < 1e-9
    for h in expected:  # and every knot's hull is drawn
        assert min(h.symmetric_difference(g).area for g in drawn) < 1e-9
    plt.close(fig)


def test_footholds_numbered_in_touchdown_order(runs):
    d = runs["pushed"]
    traj = read_trajectory(d)
    steps = []  # (t, leg, foothold) of every touch-down, by a loop over the flags
    for k in range(1, traj.n_knots):
        for j in range(4):
            if traj.stance[k, j] and not traj.stance[k - 1, j]:
                steps.append((traj.t[k], j, traj.feet[k, j]))
    steps.sort(key=lambda s: (s[0], s[1]))
    fig = _figure(d)
    texts = {t.get_gid(): t for t in fig.axes[0].texts if (t.get_gid() or "").startswith("step")}
    assert len(texts) == len(steps) > 8
    for n, (_, _, p) in enumerate(steps, start=1):
        t = texts[f"step {n}"]
        assert t.get_text() == str(n)
        np.testing.assert_allclose(t.xy, p, atol=1e-12)
    plt.close(fig)


def test_push_arrows_and_heading(runs):
    pushed, turning = _figure(runs["pushed"]), _figure(runs["turning"])
    for fig, n_push, turns in ((pushed, 1, False), (turning, 0, True)):
        for ax in fig.axes:
            assert sum(p.get_gid() == "push" for p in ax.patches) == n_push
            assert any(c.get_gid() == "heading" for c in ax.collections) == turns
    traj = read_trajectory(runs["pushed"])
    arrow = next(p for p in pushed.axes[0].patches if p.get_gid() == "push")
    k = int(np.searchsorted(traj.t, 8.0))  # the arrow starts at the CoM where the push acts
    xy = arrow.get_path().vertices  # pointing -y (the force): its tail is its highest point
    assert abs(xy[:, 0].mean() - traj.com[k, 0]) < 0.02
    assert xy[:, 1].max() == pytest.approx(traj.com[k, 1], abs=1e-6)
    assert xy[:, 1].min() < traj.com[k, 1] - 0.05
    plt.close(pushed)
    plt.close(turning)


def test_zmp_never_in_a_leg_colour_and_legend_outside(runs):
    fig = _figure(runs["turning"])
    legs = {to_rgb(c) for c in pw.LEG_COLORS}
    ax = fig.axes[0]
    for line in ax.lines:
        if line.get_linestyle() not in ("None", ""):  # a curve, not a foothold marker
            assert to_rgb(line.get_color()) not in legs
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert not legend.overlaps(ax.get_window_extent())  # hides nothing
    plt.close(fig)


def test_files_at_their_sizes_and_filter_named(runs):
    d = runs["pushed"]
    paths = pw.plot_walk(d)
    assert [p.name for p in paths] == ["plane.png", "velocity.png"]
    for p, (w, h) in zip(paths, (pw.PLANE_SIZE, pw.VELOCITY_SIZE), strict=True):
        with Image.open(p) as im:
            assert im.size == (round(w * pw.DPI), round(h * pw.DPI))
    fig = pw.velocity_figure(read_trajectory(d), list(read_summary(d).pushes))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("zero-phase" in s and "0.2 Hz" in s and "filtfilt" in s for s in labels)
    plt.close(fig)

"""Closed-loop walks: the properties of issue 2, checked with independent geometry (scipy)."""

import numpy as np
import pytest

from conftest import SCENARIOS, hull_contains, square_corners

pytestmark = pytest.mark.scenario

ALL = list(SCENARIOS)


def _push_displacement(traj):
    """Largest CoM displacement a push adds inside one knot interval (m)."""
    a = np.linalg.norm(traj.push_acc, axis=1).max(initial=0.0)
    return 0.5 * a * traj.params.dt**2


@pytest.mark.parametrize("name", ALL)
def test_three_feet_down_and_stance_feet_still(walks, name):
    tr = walks(name)
    assert tr.stance.sum(axis=1).min() >= 3
    for j in range(4):
        both = tr.stance[1:, j] & tr.stance[:-1, j]
        moved = np.linalg.norm(tr.feet[1:, j] - tr.feet[:-1, j], axis=1)[both]
        assert moved.max(initial=0.0) == 0.0, f"leg {j + 1} slid while in stance"


@pytest.mark.parametrize("name", ALL)
def test_zmp_inside_hull_of_stance_squares(walks, name):
    tr = walks(name)
    # the executed ZMP is the planned one, shifted by the push displacement of the last interval
    tol = 1e-6 + _push_displacement(tr)
    worst = -np.inf
    for k in range(len(tr.t)):
        feet = tr.feet[k][tr.stance[k]]
        inside, excess = hull_contains(square_corners(feet, tr.params.delta_p), tr.zmp[k], tol)
        worst = max(worst, excess)
        assert inside, f"t={tr.t[k]:.2f}: ZMP {tr.zmp[k]} outside the δp-square hull by {excess}"
    # figure of the report's model against the physical point contacts
    out_pt = max(
        hull_contains(tr.feet[k][tr.stance[k]], tr.zmp[k], 0.0)[1] for k in range(len(tr.t))
    )
    print(
        f"\n{name}: largest ZMP excess over the δp-square hull {worst:.2e} m; "
        f"over the point-contact polygon {max(out_pt, 0.0) * 1e3:.1f} mm"
    )


@pytest.mark.parametrize("name", ALL)
def test_every_leg_steps_in_each_walking_segment(walks, name):
    tr = walks(name)
    for start, end, v in tr.scenario.segment_bounds():
        if np.linalg.norm(v) < tr.params.v_min_step or end - start < 2 * tr.params.T:
            continue
        sel = (tr.t >= start + tr.params.T) & (tr.t < end)
        swung = (~tr.stance[sel]).any(axis=0)
        assert swung.all(), f"segment {start}-{end}: legs {np.where(~swung)[0] + 1} never stepped"


def _tracking(tr):
    t, vel = tr.t, tr.com_vel
    for start, end, v in tr.scenario.segment_bounds():
        speed = np.linalg.norm(v)
        if speed == 0 or end - start < 4 * tr.params.T:
            continue
        sel = (t >= 0.5 * (start + end)) & (t < end)
        yield v, vel[sel].mean(axis=0)


@pytest.mark.parametrize(
    "name",
    ["report", "report-push", "diagonal", "backward-alpha", "lateral-lr", "forward-lr-alpha"],
)
def test_tracking_second_half_of_segments(walks, name):
    tr = walks(name)
    checked = 0
    for v, mean in _tracking(tr):
        lateral = abs(v[1]) > abs(v[0])
        tol = 0.2 if lateral else 0.1
        err = np.linalg.norm(mean - v) / np.linalg.norm(v)
        print(f"\n{name}: v_ref {v} mean {np.round(mean, 4)} error {100 * err:.1f} %")
        assert err <= tol, f"{name}: v_ref {v}, mean {mean}, error {err:.3f} > {tol}"
        checked += 1
    assert checked >= 1


def test_long_walk_does_not_diverge(walks):
    tr = walks("long")
    assert len(tr.t) == int(round(60.0 / tr.params.dt))
    assert np.all(np.isfinite(tr.com)) and np.abs(tr.com_vel).max() < 0.5
    # the CoM stays over the feet: never farther than the stance size from their centroid
    centre = tr.feet.mean(axis=1)
    assert np.linalg.norm(tr.com - centre, axis=1).max() < 0.3
    # it stops when asked: the last 2 s of the stop segment are nearly still
    assert np.abs(tr.com_vel[tr.t > 58.0]).max() < 0.02


def test_push_deviates_plan_in_push_direction(walks):
    base, push = walks("report"), walks("report-push")
    p = push.scenario.pushes[0]
    after = (push.t > p.start) & (push.t < p.start + 1.5)
    dy = push.com[after, 1] - base.com[after, 1]
    assert dy.min() < -0.01  # the CoM is pushed toward -y ...
    # ... and the footholds adapt: landings differ from the undisturbed walk by far more
    # than solver noise (1e-8 m)
    adapt = np.abs(push.footholds - base.footholds).max()
    print(
        f"\nlargest CoM deviation {dy.min() * 1e3:.1f} mm, foothold adaptation {adapt * 1e3:.1f} mm"
    )
    assert adapt > 1e-3

"""The envelope walked: the speeds the robot accepts are the speeds it reaches.

Each walk is written with ``write_walk`` and read back with numpy; the mean velocity of the
second half, the ZMP against the wheels' polygon of the standing feet (shapely) and the
footspan bounds (26) are recomputed from the file.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point

from centauro_gait import Params
from centauro_gait.scenario import Scenario, Segment
from centauro_gait.walk.output import write_walk
from centauro_gait.walk.runner import run_scenario

pytestmark = pytest.mark.scenario

#: Table 1 pairs (i, j) of (26) as array indices, p_i - p_j: left-right, then front-back.
PAIRS = (((0, 1), (3, 2)), ((1, 2), (0, 3)))


def _walk(tmp_path, v, duration=20.0, **params):
    sc = Scenario("envelope", duration, (Segment(0.0, tuple(v)),), params=params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a clipped command warns; not the subject here
        traj = run_scenario(sc)
    assert traj.fall is None, traj.fall
    write_walk(traj, tmp_path)
    npz = np.load(tmp_path / "trajectory.npz")
    return sc.make_params(), {k: npz[k] for k in npz.files}


def _check_safe(p: Params, a: dict) -> None:
    """≥ 3 feet, ZMP in the wheels' polygon (1 mm), footspan (26) (1e-6 m), from the file."""
    assert a["stance"].sum(axis=1).min() >= 3
    for k in range(len(a["t"])):
        feet = a["feet"][k][a["stance"][k]]
        hull = MultiPoint([tuple(f) for f in feet]).convex_hull
        z = Point(*a["zmp"][k])
        assert hull.covers(z) or hull.exterior.distance(z) <= 1e-3, a["t"][k]
    for (lo, hi), pairs in (
        ((p.footspan_lr_min, p.footspan_lr_max), PAIRS[0]),
        ((p.footspan_fb_min, p.footspan_fb_max), PAIRS[1]),
    ):
        for i, j in pairs:
            both = a["stance"][:, i] & a["stance"][:, j]
            d = a["feet"][both, i] - a["feet"][both, j]
            assert np.all(d >= np.asarray(lo) - 1e-6) and np.all(d <= np.asarray(hi) + 1e-6)


def _second_half_mean(a: dict) -> np.ndarray:
    t = a["t"]
    return a["com_vel"][t >= 0.5 * (t[-1] + a["t"][1] - a["t"][0])].mean(axis=0)


@pytest.mark.parametrize("alpha", [0.5, 0.4])
def test_left_right_forward_at_low_speed_within_ten_percent(tmp_path, alpha):
    p, a = _walk(tmp_path, (0.05, 0.0), partition="left-right", alpha=alpha)
    mean = _second_half_mean(a)
    assert abs(mean[0] - 0.05) <= 0.1 * 0.05, mean
    _check_safe(p, a)


def test_the_envelope_forward_speed_is_reached(tmp_path):
    vmax = Params().max_speed((1.0, 0.0))
    assert vmax >= 0.2
    p, a = _walk(tmp_path, (vmax, 0.0))
    np.testing.assert_array_equal(a["v_ref"], a["cmd"][:, :2])  # inside: not clipped
    mean = _second_half_mean(a)
    assert abs(mean[0] - vmax) <= 0.1 * vmax and abs(mean[1]) < 0.01 * vmax, mean
    _check_safe(p, a)
    # the walk used a shorter stride than Table 1: a leg's touchdowns < 3 s apart
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    gaps = np.diff(a["t"][lands])
    assert gaps.size >= 3 and gaps.max() < p.T - 0.5


def test_fixed_stride_mode_keeps_table1_and_its_envelope(tmp_path):
    p = Params(stride_mode="fixed")
    vmax = p.max_speed((1.0, 0.0))
    assert vmax == pytest.approx(0.4 / 3.0)
    p, a = _walk(tmp_path, (0.3, 0.0), stride_mode="fixed")
    np.testing.assert_allclose(a["v_ref"][-1], [vmax, 0.0])
    mean = _second_half_mean(a)
    assert abs(mean[0] - vmax) <= 0.1 * vmax, mean
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    np.testing.assert_allclose(np.diff(a["t"][lands]), p.T, atol=1e-9)


def _whole_strides_mean(a: dict) -> np.ndarray:
    """Mean CoM velocity over the last whole strides inside the second half: n = ⌊half / T_s⌋
    strides ending at the end of the walk, T_s the time between leg 0's last touchdowns in the
    file. A crawl's CoM sways with the stride (cm, at every speed); a window of a fractional
    number of strides adds that sway's phase to the mean, a whole number of strides does not."""
    t, dt = a["t"], a["t"][1] - a["t"][0]
    end = t[-1] + dt
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    stride = float(np.median(np.diff(t[lands])[-3:]))
    n = int(np.floor(0.5 * end / stride + 1e-9))
    return a["com_vel"][t >= end - n * stride - 1e-9].mean(axis=0)


def test_asymmetric_split_across_the_pairs_at_low_speed_within_ten_percent(tmp_path):
    """Left-right with α = 0.4 at 292.5° (diagonal, mostly across the pairs), 0.2 × the
    envelope (0.026 m/s): 10.9 % slow before each pair's across inset followed its system's
    share of the ZMP (``Params.inset_across``; the heavier system's point sat 1.5 × deeper
    in the stance triangle than the δp-square needs)."""
    u = np.array([np.cos(np.radians(292.5)), np.sin(np.radians(292.5))])
    v = 0.2 * Params(partition="left-right", alpha=0.4).max_speed(u) * u
    p, a = _walk(tmp_path, v, partition="left-right", alpha=0.4)
    mean = _whole_strides_mean(a)
    assert np.linalg.norm(mean - v) <= 0.1 * np.linalg.norm(v), (mean, v)
    _check_safe(p, a)

"""Turning walks written by the CLI, checked on the written files only (numpy, scipy, shapely).

Scenarios: turns in place at 0.1 and 0.2 rad/s for 90° and back (the 0.2 rad/s turn shortens the
stride, ``envelope.turn_shortening``), a 1 m circle at 0.1 m/s, forward walking while turning, a
waypoint square of side 2 m, and each of them again with a 60 N × 0.3 s push (in the first half
of a constant-command segment, so the tracking of its second half is checked too). A turn
in place at 0.3 rad/s is beyond what the shortest stride lets the feet follow: it may only end
as a clean walk or a detected fall (footspan in the body frame), never as an unsafe success.
Every file passes ``benchmarks/check_run.py`` (≥ 3 feet, no sliding
foot, the ZMP in the wheels' polygon at and between knots, footspan (26) in the body frame of the
planned heading, DCM bound), and the tracking over the second half of each constant-command
segment is within 10 % in yaw rate and forward speed, 20 % lateral (heading frame).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from centauro_gait.cli import main  # noqa: E402
from check_run import check_run  # noqa: E402

#: Mean drift (m/s) allowed on an axis whose command is 0 (a turn in place sways the CoM
#: from one stance triangle to the next; measured 1.2 mm/s at 0.2 rad/s).
DRIFT = 0.005

PUSH = "[[push]]\nstart = {t}\nduration = 0.3\nforce = [0.0, -60.0]\n"


def segments(*rows: tuple[float, list[float]]) -> str:
    return "".join(f"[[segment]]\nstart = {s}\nv = {v}\n" for s, v in rows)


def turn_in_place(wz: float) -> str:
    t90 = math.pi / 2 / wz
    return f"duration = {2 + 2 * t90 + 4:.2f}\n" + segments(
        (0.0, [0.0, 0.0]),
        (2.0, [0.0, 0.0, wz]),
        (2.0 + t90, [0.0, 0.0, -wz]),
        (2.0 + 2 * t90, [0.0, 0.0]),
    )


CIRCLE = "duration = 30.0\n" + segments((0.0, [0.0, 0.0]), (2.0, [0.1, 0.0, 0.1]))
FORWARD_TURN = "duration = 30.0\n" + segments((0.0, [0.0, 0.0]), (2.0, [0.08, 0.02, -0.05]))
SQUARE = (
    "duration = 120.0\n"
    + "".join(f"[[waypoint]]\nx = {x}\ny = {y}\n" for x, y in ((2.0, 0.0), (2.0, 2.0), (0.0, 2.0)))
    + "[[waypoint]]\nx = 0.0\ny = 0.0\nyaw = 0.0\n"
)

CASES = {
    "turn01": turn_in_place(0.1),
    "turn02": turn_in_place(0.2),
    "circle": CIRCLE,
    "forward_turn": FORWARD_TURN,
    "square": SQUARE,
    "circle_push": CIRCLE + PUSH.format(t=12.0),
    "turn01_push": turn_in_place(0.1) + PUSH.format(t=6.0),
    "turn02_push": turn_in_place(0.2) + PUSH.format(t=4.0),
    "forward_turn_push": FORWARD_TURN + PUSH.format(t=8.0),
    "square_push": SQUARE + PUSH.format(t=30.0),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    out = {}
    for name, text in CASES.items():
        d = tmp_path_factory.mktemp(name)
        (d / f"{name}.toml").write_text(text)
        assert (
            main(
                [
                    "walk",
                    "--scenario",
                    str(d / f"{name}.toml"),
                    "--out",
                    str(d / "run"),
                    "--no-plots",
                    "--quiet",
                ]
            )
            == 0
        ), name
        out[name] = d / "run"
    return out


def load(run: Path) -> tuple[dict, dict]:
    with np.load(run / "trajectory.npz") as z:
        arr = {k: z[k] for k in z.files}
    return arr, json.loads((run / "summary.json").read_text())


@pytest.mark.scenario
@pytest.mark.parametrize("name", sorted(CASES))
def test_files_pass_the_independent_checker(runs, name):
    res = check_run(runs[name])
    assert not res.violations, [(v.kind, v.what, v.worst) for v in res.violations]
    arr, summary = load(runs[name])
    assert summary["fall"] is None and not arr["recovered"].any()


def heading_velocity(arr: dict, sel: np.ndarray) -> np.ndarray:
    c, s = np.cos(arr["yaw"][sel]), np.sin(arr["yaw"][sel])
    v = arr["com_vel"][sel]
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=1)


@pytest.mark.scenario
@pytest.mark.parametrize(
    "name",
    [f"{n}{p}" for n in ("turn01", "turn02", "circle", "forward_turn") for p in ("", "_push")],
)
def test_tracking_in_the_heading_frame(runs, name):
    arr, _ = load(runs[name])
    t, cmd = arr["t"], arr["cmd"]
    starts = np.flatnonzero(np.r_[True, np.any(np.diff(cmd, axis=0) != 0, axis=1)])
    ends = np.r_[starts[1:], len(t)]
    checked = 0
    for a, b in zip(starts, ends, strict=True):
        c = cmd[a]
        sel = np.arange((a + b) // 2, b)
        if c[2] == 0 and not c[:2].any() or len(sel) < 20:
            continue
        rate = np.diff(arr["yaw"][sel]).mean() / arr["dt"]
        assert abs(rate - c[2]) <= 0.1 * abs(c[2]) + 1e-9, (name, rate, c)
        v = heading_velocity(arr, sel).mean(axis=0)
        for ax, rel in ((0, 0.1), (1, 0.2)):  # forward 10 %, lateral 20 %
            bound = rel * abs(c[ax]) if c[ax] else DRIFT
            assert abs(v[ax] - c[ax]) <= bound, (name, ax, v, c)
        checked += 1
    assert checked >= 1


@pytest.mark.scenario
@pytest.mark.parametrize("name", ["circle", "circle_push"])
def test_circle_radius(runs, name):
    arr, _ = load(runs[name])
    half = arr["com"][len(arr["t"]) // 2 :]

    def res(q):
        return np.hypot(half[:, 0] - q[0], half[:, 1] - q[1]) - q[2]

    radius = least_squares(res, [0.0, 1.0, 1.0]).x[2]
    assert abs(radius - 1.0) <= 0.05, radius


@pytest.mark.scenario
@pytest.mark.parametrize("name", ["square", "square_push"])
def test_square_waypoints_reached(runs, name):
    arr, summary = load(runs[name])
    com = arr["com"]
    for x, y in ((2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)):
        assert np.hypot(com[:, 0] - x, com[:, 1] - y).min() <= 0.05, (x, y)
    assert np.hypot(*com[-1]) <= 0.05
    assert all(w["reached_at"] is not None for w in summary["waypoints"])


@pytest.mark.scenario
def test_too_fast_turn_is_a_detected_fall_not_a_success(tmp_path):
    path = tmp_path / "turn03.toml"
    path.write_text(turn_in_place(0.3))
    rc = main(
        ["walk", "--scenario", str(path), "--out", str(tmp_path / "run"), "--no-plots", "--quiet"]
    )
    res = check_run(tmp_path / "run")
    assert not res.violations, [(v.kind, v.what, v.worst) for v in res.violations]
    _, summary = load(tmp_path / "run")
    if rc == 0:
        assert summary["fall"] is None
    else:
        assert rc == 3 and "footspan" in summary["fall"]["reason"]


def test_yaw_rate_beyond_the_turning_envelope_is_clipped_with_a_warning():
    """0.3 rad/s in place is beyond the turning envelope (one stride of the shortest stride
    time turns at most 2 asin(b / L) under the feet): the runner walks the envelope's rate,
    warns once for the segment, stores the command as given; the heading (from the written
    yaw) turns at the bound, not faster, and the walk is clean."""
    import warnings

    from centauro_gait.planning.envelope import shortenings, stride_time, turn_bound
    from centauro_gait.planning.params import Params
    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.runner import run_scenario, turn_rate_bound

    p = Params()
    bound = turn_bound(p) / stride_time(p, shortenings(p)[-1])
    assert turn_rate_bound(p) == pytest.approx(bound) and bound < 0.3
    sc = Scenario("fast-turn", 9.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.0, 0.0), 0.3)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = run_scenario(sc)
    mine = [str(w.message) for w in caught if "turning envelope" in str(w.message)]
    assert len(mine) == 1 and "1 s" in mine[0] and "0.3 rad/s" in mine[0], mine
    assert traj.fall is None
    assert traj.extra["clipped"] == [
        {"start": 1.0, "cmd": [0.0, 0.0, 0.3], "v_ref": [0.0, 0.0], "wz": bound}
    ]
    np.testing.assert_array_equal(traj.cmd[traj.t >= 1.0, 2], 0.3)  # as given
    rate = np.diff(traj.yaw) / p.dt
    assert rate.max() <= bound + 1e-9 and rate.max() >= 0.9 * bound

"""Turning in the MPC itself (receding loop executing the first interval of each plan).

* Rotation equivariance: a walk started at heading ψ0 with the stance and state turned by ψ0
  gives the straight walk's plans turned by R(ψ0) (the frame of the QP is the heading's).
* A circle: [0.1 m/s, 0, 0.1 rad/s] walks a circle of radius v/ω = 1 m (fitted with scipy).
"""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from shared_walks import assert_counts_match, counts

from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.params import Params


def walk(mpc: WalkingMPC, x0: np.ndarray, cmds) -> list:
    x, plans = x0.copy(), []
    for cmd in cmds:
        plan = mpc.step(x, cmd)
        plans.append(plan)
        x = plan.state[1]
    return plans


@pytest.mark.parametrize("fast", [True, False])
def test_rotation_equivariance(fast):
    psi = 0.7
    R = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    cmds = [np.array([0.1, 0.03])] * 60
    straight = walk(WalkingMPC(Params(), fast=fast), np.zeros(6), cmds)
    turned = walk(WalkingMPC(Params(), fast=fast, yaw=psi), np.zeros(6), cmds)
    for a, b in zip(straight, turned, strict=True):
        np.testing.assert_allclose(b.com, a.com @ R.T, atol=1e-9)
        np.testing.assert_allclose(b.footholds, a.footholds @ R.T, atol=1e-9)
        np.testing.assert_allclose(b.zmp, a.zmp @ R.T, atol=1e-9)
        assert np.all(b.yaw == psi)


@pytest.mark.scenario
def test_circle_radius_and_yaw_rate():
    v, wz = 0.1, 0.1
    plans = walk(WalkingMPC(Params()), np.zeros(6), [np.array([v, 0.0, wz])] * 800)
    com = np.array([p.com[0] for p in plans])
    yaw = np.array([p.yaw[0] for p in plans])
    half = com[len(com) // 2 :]

    def res(q):
        return np.hypot(half[:, 0] - q[0], half[:, 1] - q[1]) - q[2]

    centre_radius = least_squares(res, [0.0, 1.0, 1.0]).x
    assert abs(centre_radius[2] - v / wz) <= 0.05 * v / wz
    rate = np.diff(yaw[len(yaw) // 2 :]) / 0.05
    assert abs(rate.mean() - wz) <= 0.1 * wz
    assert not any(p.recovered for p in plans)


# ------------------------------------------------------------------ the fast path while turning
#: The reference path solved tightly (as in test_cached.py): DAQP's default primal tolerance
#: lets the reference move the solution by a few 1e-6; the fast path solves to 1e-9.
TIGHT = {"primal_tol": 1e-12}


def _turn_in_place(n_quarter: int = 320):
    return [np.array([0.0, 0.0, 0.1])] * n_quarter + [np.array([0.0, 0.0, -0.1])] * n_quarter


def _circle():
    return [np.array([0.1, 0.0, 0.1])] * 400


def _forward_turn():
    return [np.array([0.1, 0.0])] * 60 + [np.array([0.12, 0.02, -0.15])] * 240


def _lockstep(cmds, params=None, follower=None):
    """The reference (tight) and the fast path on the same measured states (the reference's);
    with ``follower`` the commands come from it, on the reference plan's CoM and heading."""
    p = Params(**(params or {}))
    ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
    fast = WalkingMPC(p, fast=True)
    x = np.zeros(6)
    for k, cmd in enumerate(cmds):
        if follower is not None:
            cmd = follower.command(k * p.dt, x[0:2], ref.heading.psi)
        pa, pb = ref.step(x, cmd), fast.step(x, cmd)
        yield k, ref, fast, pa, pb
        x = pa.state[1]


def _square_follower():
    from centauro_gait.planning.follower import FollowerParams, PathFollower, Waypoint

    side = 0.6
    wps = [Waypoint(side, 0.0), Waypoint(side, side), Waypoint(0.0, side, yaw=math.pi)]
    return PathFollower(wps, FollowerParams(speed=0.1, wz_max=0.1))


@pytest.mark.parametrize(
    "walk_name, params",
    [
        ("turn-in-place", {}),
        ("circle", {}),
        ("forward-turn", {}),
        ("waypoints", {}),
        ("circle", {"support": "point"}),
        ("forward-turn", {"partition": "adaptive"}),
        ("circle", {"zmp_model": "swing_legs"}),
    ],
)
def test_fast_path_gives_the_reference_plan_while_turning(walk_name, params):
    """The cached path on turning walks: the reference plan to 1e-6 m at every iteration
    (CoM, ZMP, footholds, heading), the cached structures and DAQP in use while turning."""
    cmds = {
        "turn-in-place": _turn_in_place(),
        "circle": _circle(),
        "forward-turn": _forward_turn(),
        "waypoints": [None] * 700,
    }[walk_name]
    follower = _square_follower() if walk_name == "waypoints" else None
    worst, turning, total_turn = 0.0, 0, 0.0
    for k, _ref, fast, pa, pb in _lockstep(cmds, params, follower):
        dev = max(
            np.abs(pa.com - pb.com).max(),
            np.abs(pa.zmp - pb.zmp).max(),
            np.abs(pa.footholds - pb.footholds).max(),
        )
        worst = max(worst, dev)
        assert dev < 1e-6, f"step {k}: CoM/ZMP/foothold deviation {dev:.2e} m"
        np.testing.assert_array_equal(pa.yaw, pb.yaw)
        if fast._turn is not None:
            turning += 1
            assert pb.solver == "daqp-fast"
        total_turn = max(total_turn, abs(pa.yaw[0]))
    print(f"\n{walk_name} {params}: largest deviation {worst:.1e} m over {k + 1} steps")
    assert turning > 100 and total_turn > 0.5  # the walk turned, on the cached path
    assert fast.strategy.current.hits > 0


def test_cached_qp_equals_build_qp_while_turning():
    """The QP the fast path solves while turning (H, g with the turned residuals, the footspan
    rows at both headings, rebuilt from the least-distance data) is build_qp's with the heading
    plan, at iterations of a circle and of a turn in place."""
    from test_cached import _assert_same_qp

    from centauro_gait.planning.qp.build import build_qp

    compared = 0
    for cmds in (_circle()[:300], _turn_in_place(150)):
        for k, ref, fast, _pa, pb in _lockstep(cmds):
            if k % 7 or fast._turn is None:
                continue
            last = fast.strategy.current.last
            v, feet = last["zv"][0:2], last["feet"]  # the data in the frame of knot 0
            qa = build_qp(ref.params, pb.phase, last["b"], v, feet, ref.maps, fast._turn)
            _assert_same_qp(qa, fast.last_qp)
            compared += 1
    assert compared > 40


@pytest.mark.parametrize(
    "walk_name, params",
    [
        ("turn-in-place", {}),
        ("circle", {"support": "point"}),
        ("forward-turn", {"partition": "adaptive"}),
        ("waypoints", {}),
        ("turn-in-place", {"zmp_model": "swing_legs"}),
    ],
)
def test_prefetch_while_turning_keeps_the_plan(walk_name, params):
    """``WalkingMPC.prefetch`` after every step of a turning walk: the plans are the plain fast
    path's (same states) to 1e-12 m, a step whose command is the last one's builds no
    structure and uses the setup prefetch made (heading plan, turned rows and gradient), and
    a changed command (the follower's, every step) only leaves the work to the step.

    Not bit for bit in general: the caches memoise per structure and template what the first
    phase meeting it gave (gradient maps, turning times, the Hessian of weights equal to
    1e-12), and prefetch also meets the phases of a command that then changes, so its first
    instances can be others, equal to the last bits (1e-16 m seen on ``forward-turn``)."""
    cmds = {
        "turn-in-place": _turn_in_place(200),
        "circle": _circle()[:300],
        "forward-turn": _forward_turn(),
        "waypoints": [None] * 500,
    }[walk_name]
    follower = _square_follower() if walk_name == "waypoints" else None
    p = Params(**params)
    plain, pre = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    x, last_cmd, same, turning = np.zeros(6), None, 0, 0
    for k, cmd in enumerate(cmds):
        if follower is not None:
            cmd = follower.command(k * p.dt, x[0:2], plain.heading.psi)
        pa = plain.step(x, cmd)
        before = counts(pre.strategy)
        used = before["prepared"]
        pb = pre.step(x, cmd)
        after = counts(pre.strategy)
        for f in ("com", "zmp", "footholds", "yaw"):
            dev = np.abs(getattr(pb, f) - getattr(pa, f)).max()
            assert dev <= 1e-12, f"step {k}: {f} differs by {dev:.1e} from the plain fast path"
        if last_cmd is not None and np.array_equal(cmd, last_cmd):
            same += 1
            assert after["misses"] == before["misses"], f"step {k}: a build despite prefetch"
            assert after["prepared"] > used, f"step {k}: the prefetched setup was not used"
        turning += pre._turn is not None
        pre.prefetch()
        last_cmd = np.array(cmd, dtype=float)
        x = pa.state[1]
    assert_counts_match(pre.strategy)
    assert turning > 100
    assert same > 0.9 * len(cmds) if follower is None else same < 0.5 * len(cmds)


def test_stop_after_a_turn_in_place():
    """Walk forward, stop, walk sideways, stop, turn in place, stop: while the heading rate
    runs down after the last stop the robot stands, a turning step without footspan rows
    (``turn_footspan`` with no pairs raised a reshape error there before, step 261); the
    fast path gives the reference plan (1e-6 m) through it."""
    p = Params()
    ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
    fast = WalkingMPC(p, fast=True)
    x = np.zeros(6)
    cmds = [(0.1, 0.0, 0.0)] * 60 + [(0.0, 0.0, 0.0)] * 40 + [(0.0, 0.08, 0.0)] * 61
    cmds += [(0.0, 0.0, 0.0)] * 39 + [(0.0, 0.0, 0.3)] * 50 + [(0.0, 0.0, 0.0)] * 30
    for k, cmd in enumerate(cmds):
        pa, pb = ref.step(x, cmd), fast.step(x, cmd)
        for f in ("com", "zmp", "footholds", "yaw"):
            dev = np.abs(getattr(pb, f) - getattr(pa, f)).max()
            assert dev <= 1e-6, f"step {k}: {f} differs by {dev:.1e} from the reference"
        x = pa.state[1]

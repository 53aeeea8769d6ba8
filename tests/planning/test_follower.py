"""The path follower on an ideal omnidirectional base with a first-order lag (no planner):
every waypoint is passed within 5 cm, the last one is held, the commands respect the limits."""

import math

import numpy as np
import pytest

from centauro_gait.exceptions import ScenarioError
from centauro_gait.planning.follower import FollowerParams, PathFollower, Waypoint


def drive(follower: PathFollower, t_end: float, dt: float = 0.05, lag: float = 0.3):
    """Integrate p, ψ with commanded velocities followed through a first-order lag."""
    p, psi, v, wz = np.zeros(2), 0.0, np.zeros(2), 0.0
    path, cmds = [], []
    for i in range(int(t_end / dt)):
        cmd = follower.command(i * dt, p, psi)
        cmds.append(cmd)
        c, s = math.cos(psi), math.sin(psi)
        v_world = np.array([c * cmd[0] - s * cmd[1], s * cmd[0] + c * cmd[1]])
        v += dt / lag * (v_world - v)
        wz += dt / lag * (cmd[2] - wz)
        p, psi = p + dt * v, psi + dt * wz
        path.append((p[0], p[1], psi))
    return np.array(path), np.array(cmds)


def test_square_path():
    side = 2.0
    wps = [Waypoint(side, 0), Waypoint(side, side), Waypoint(0, side), Waypoint(0, 0, yaw=0.0)]
    params = FollowerParams(speed=0.1, wz_max=0.2)
    f = PathFollower(wps, params)
    path, cmds = drive(f, 200.0)
    assert f.done
    for w in wps:
        closest = np.min(np.hypot(path[:, 0] - w.x, path[:, 1] - w.y))
        assert closest <= 0.05, (w, closest)
    assert np.hypot(*path[-1, :2]) <= 0.05
    assert abs(math.remainder(path[-1, 2], 2 * math.pi)) <= 0.06
    assert np.all(np.hypot(cmds[:, 0], cmds[:, 1]) <= params.speed + 1e-12)
    assert np.all(np.abs(cmds[:, 2]) <= params.wz_max + 1e-12)
    assert np.all(cmds[-20:] == 0.0)  # stopped


def test_turn_in_place_waypoint():
    f = PathFollower([Waypoint(0.0, 0.0, yaw=math.pi / 2)], FollowerParams(wz_max=0.1))
    path, cmds = drive(f, 40.0)
    assert f.done and abs(path[-1, 2] - math.pi / 2) <= 0.06
    assert np.max(np.hypot(cmds[:, 0], cmds[:, 1])) == 0.0


@pytest.mark.parametrize("field", ["speed", "wz_max", "reach_tolerance"])
def test_bad_follower_params(field):
    with pytest.raises(ScenarioError, match=field):
        FollowerParams(**{field: -1.0})
    with pytest.raises(ScenarioError, match="waypoint"):
        PathFollower([])

"""Point-contact safety (beyond the report): the executed ZMP stays inside the wheels'
support polygon with the margin, at knots and between knots (independent scipy geometry)."""

import functools

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from centauro_gait.planning.cart_table import discretize, push_increment, zmp_matrix
from centauro_gait.scenario import Push, Scenario
from centauro_gait.walk.runner import run_scenario
from conftest import random_segments

pytestmark = pytest.mark.scenario


def point_margins(feet: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Signed distances (m) of the points z (n, 2) to the boundary of hull(feet): > 0 inside."""
    eq = ConvexHull(feet).equations
    return -(z @ eq[:, :2].T + eq[:, 2]).max(axis=1)


@functools.cache
def _taylor(dt: float, n: int) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """The cart-table maps (A, B) to the n instants τ = dt s/(n+1), s = 1..n, stacked
    (n, 6, 6) and (n, 6, 3), and those instants (s): the same for every interval."""
    taus = [dt * s / (n + 1) for s in range(1, n + 1)]
    A, B = zip(*(discretize(tau) for tau in taus), strict=True)
    return np.array(A), np.array(B), taus


def between_knot_zmp(tr, k: int, n: int = 10) -> np.ndarray:
    """Executed ZMP at n instants strictly inside [t_k, t_k+1] under the constant jerk."""
    p = tr.params
    x = np.concatenate([tr.com[k], tr.com_vel[k], tr.com_acc[k]])
    A, B, taus = _taylor(p.dt, n)
    Cz = zmp_matrix(p.omega)
    states = A @ x + B @ tr.jerk[k]
    states += np.array([push_increment(tr.push_acc[k], tau) for tau in taus])
    return states @ Cz.T


def random_walk(seed: int) -> Scenario:
    rng = np.random.default_rng(seed)
    segs = random_segments(rng, 2.0, 30.0, 0.2, (5, 9))
    force = rng.uniform(-40, 40, size=2)
    return Scenario(
        f"random{seed}",
        30.0,
        tuple(segs),
        (Push(float(rng.uniform(8, 25)), 0.3, tuple(map(float, force))),),
        {
            "partition": str(rng.choice(["front-back", "left-right"])),
            "alpha": float(rng.uniform(0.35, 0.65)),
        },
    )


NAMES = ["report", "report-push", "diagonal", "lateral-lr", "long"]
_RANDOM: dict[int, object] = {}


def _traj(walks, name):
    if isinstance(name, int):
        if name not in _RANDOM:
            _RANDOM[name] = run_scenario(random_walk(name))
        return _RANDOM[name]
    return walks(name)


@pytest.mark.parametrize("name", NAMES + [11, 12, 13])
def test_zmp_inside_point_polygon_with_margin(walks, name):
    tr = _traj(walks, name)
    margin = tr.params.zmp_margin
    assert tr.params.support in ("point", "hybrid")
    at_knots, between = [], []
    for k in range(len(tr.t)):
        # knot k (from 1) and, during (t_k, t_k+1), the stance feet are those of knot k
        # (swing: lift-off <= t < td): one hull for both
        feet = tr.feet[k][tr.stance[k]]
        at = [tr.zmp[k]] if k > 0 else []
        inside = list(between_knot_zmp(tr, k)) if k < len(tr.t) - 1 else []
        m = point_margins(feet, np.array(at + inside))
        at_knots.extend(m[: len(at)])
        between.extend(m[len(at) :])
    at_knots, between = np.array(at_knots), np.array(between)
    print(
        f"\n{name}: point-polygon margin at knots min {at_knots.min() * 1e3:.2f} mm, "
        f"p5 {np.percentile(at_knots, 5) * 1e3:.1f} mm, median {np.median(at_knots) * 1e3:.1f} mm;"
        f" between knots min {between.min() * 1e3:.4f} mm"
    )
    # knots: the push of the last interval may shift the executed ZMP by at most a dt²/2
    push = 0.5 * np.linalg.norm(tr.push_acc, axis=1).max(initial=0) * tr.params.dt**2
    assert at_knots.min() >= margin - 1e-6 - push
    assert between.min() >= margin - 1e-6 - push

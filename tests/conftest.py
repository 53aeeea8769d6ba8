"""Shared fixtures: executed walks are computed once per session."""

from __future__ import annotations

import os

# Small dense products: OpenBLAS's thread pool only waits for busy cores on the shared 2-core
# machine (the reference MPC path runs 5x slower with it); results do not depend on it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest
from scipy.spatial import ConvexHull

from centauro_gait.scenario import Push, Scenario, Segment, load_scenario
from centauro_gait.walk.runner import run_scenario

_CACHE: dict[str, object] = {}


def pytest_configure(config):
    # small matrices: multi-threaded BLAS only slows the MPC down (see runner.run_scenario)
    from threadpoolctl import threadpool_limits

    config._blas_limits = threadpool_limits(limits=1, user_api="blas")


def walk(name: str):
    """Executed trajectory of a named test scenario (cached)."""
    if name not in _CACHE:
        _CACHE[name] = run_scenario(SCENARIOS[name]())
    return _CACHE[name]


def _sc(name, duration, segs, pushes=(), **params):
    return lambda: Scenario(
        name, duration, tuple(Segment(a, b) for a, b in segs), tuple(pushes), params
    )


SCENARIOS = {
    "report": lambda: load_scenario("report"),
    "report-push": lambda: load_scenario("report-push"),
    # segments of 6 strides: the second half of each holds whole strides
    "diagonal": _sc("diagonal", 21.0, [(0.0, (0.0, 0.0)), (3.0, (0.07, -0.05))]),
    "backward-alpha": _sc(
        "backward-alpha", 21.0, [(0.0, (0.0, 0.0)), (3.0, (-0.08, 0.0))], alpha=0.4
    ),
    "lateral-lr": _sc(
        "lateral-lr", 21.0, [(0.0, (0.0, 0.0)), (3.0, (0.0, -0.08))], partition="left-right"
    ),
    "forward-lr-alpha": _sc(
        "forward-lr-alpha",
        21.0,
        [(0.0, (0.0, 0.0)), (3.0, (0.12, 0.0))],
        partition="left-right",
        alpha=0.6,
    ),
    # 60 s with start/stop and direction changes
    "long": _sc(
        "long",
        60.0,
        [
            (0.0, (0.0, 0.0)),
            (2.0, (0.1, 0.03)),
            (12.0, (0.0, 0.0)),
            (16.0, (-0.05, 0.06)),
            (26.0, (0.0, -0.08)),
            (36.0, (0.12, 0.0)),
            (46.0, (-0.1, -0.04)),
            (56.0, (0.0, 0.0)),
        ],
        [Push(30.0, 0.3, (40.0, 30.0))],
    ),
}


@pytest.fixture(scope="session")
def walks():
    return walk


def hull_contains(points: np.ndarray, z: np.ndarray, tol: float) -> tuple[bool, float]:
    """(inside, largest half-plane excess) of z in the convex hull of ``points`` (scipy)."""
    hull = ConvexHull(points)
    excess = hull.equations[:, :2] @ z + hull.equations[:, 2]
    return bool(excess.max() <= tol), float(excess.max())


def square_corners(feet: np.ndarray, delta_p) -> np.ndarray:
    hx, hy = 0.5 * np.asarray(delta_p)
    offs = np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]])
    return (feet[:, None, :] + offs[None]).reshape(-1, 2)


def random_segments(
    rng: np.random.Generator, start: float, end: float, speed_lo: float, gap: tuple[float, float]
) -> list[Segment]:
    """Rest until ``start``, then segments of random direction and speed (fraction
    [speed_lo, 1] of (0.12, 0.08) m/s per axis) every ``gap`` s until ``end``."""
    segs, t = [Segment(0.0, (0.0, 0.0))], start
    while t < end:
        ang, sp = rng.uniform(0, 2 * np.pi), rng.uniform(speed_lo, 1.0)
        segs.append(Segment(round(t, 2), (0.12 * sp * np.cos(ang), 0.08 * sp * np.sin(ang))))
        t += rng.uniform(*gap)
    return segs


def fake_joints(run_id: str, n: int = 4):
    """A small ``JointTrajectory`` of ``n`` zero samples belonging to run ``run_id``."""
    from centauro_gait.runs.joints import JointTrajectory

    z = np.zeros
    return JointTrajectory(
        t=np.arange(n) * 1e-3, q=z((n, 9)), v=z((n, 8)), joint_names=("root_joint", "a", "b"),
        com_ref=z((n, 3)), feet_ref=z((n, 4, 3)), com=z((n, 3)), feet=z((n, 4, 3)),
        stance=np.ones((n, 4), bool), knee_distance=z((n, 4)), step_time=z(n), run_id=run_id,
    )  # fmt: skip


def stance_slip(wheel_pos: np.ndarray, stance: np.ndarray, grace: int) -> np.ndarray:
    """(4,) largest horizontal displacement (m) of each wheel point ``wheel_pos`` (n, 4, 3)
    within a stance run of ``stance`` (n, 4), from ``grace`` samples after its touchdown (the
    tests' own code, independent of :func:`centauro_gait.physics.evaluation.wheel_slip`)."""
    out = np.zeros(4)
    for j in range(4):
        s = np.r_[0, stance[:, j].astype(int), 0]
        idx = np.flatnonzero(np.diff(s))
        for a, b in zip(idx[::2], idx[1::2], strict=True):
            xy = wheel_pos[a + grace : b, j, :2]
            if len(xy):
                out[j] = max(out[j], float(np.linalg.norm(xy - xy[0], axis=1).max()))
    return out


@pytest.fixture(scope="session")
def slip():
    """:func:`stance_slip`, for the test modules (they are not a package)."""
    return stance_slip

"""The CoP margins of a simulation (physics/evaluation.py ``cop_margins``, shapely's array
functions) against shapely one sample at a time, on random wheel sets and forces."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point

from centauro_gait.physics.evaluation import centre_of_pressure, cop_margins


def _one(cop: np.ndarray, feet: np.ndarray) -> float:
    """Signed distance of ``cop`` to the boundary of the hull of ``feet`` (shapely objects)."""
    hull = _hull(feet)
    pt = Point(*cop)
    edge = hull.exterior if hull.geom_type == "Polygon" else hull
    d = edge.distance(pt)
    return d if hull.covers(pt) else -d


def _result(n: int, seed: int) -> SimpleNamespace:
    rng = np.random.default_rng(seed)
    feet = np.array([[0.35, 0.3], [0.35, -0.3], [-0.35, -0.3], [-0.35, 0.3]])
    pos = np.zeros((n, 4, 3))
    pos[:, :, :2] = feet + rng.normal(0.0, 0.05, (n, 4, 2))
    contact = rng.random((n, 4)) < 0.8
    contact[: n // 10] = False  # nothing touches: NaN
    contact[n // 10 : n // 5] = False
    contact[n // 10 : n // 5, rng.integers(0, 4)] = True  # one wheel: a point hull
    pos[~contact] = np.nan  # the contact point of a wheel off the floor
    fz = np.where(contact, rng.uniform(0.0, 400.0, (n, 4)), 0.0)
    # a wheel pressing under the contact threshold: in the CoP, not in the hull, so that the
    # CoP can leave the hull (negative margins)
    under = (rng.random(n) < 0.3) & (contact.sum(axis=1) == 4)
    contact[under, 0] = False
    forces = np.zeros((n, 4, 3))
    forces[:, :, 2] = fz
    forces[:, :, :2] = rng.normal(0.0, 20.0, (n, 4, 2))
    return SimpleNamespace(n=n, contact=contact, contact_pos=pos, contact_forces=forces)


@pytest.mark.parametrize("stride", [1, 3])
def test_cop_margins_equal_shapely_per_sample(stride):
    res = _result(400, seed=stride)
    idx, got = cop_margins(res, stride)
    cop = centre_of_pressure(res)
    assert np.array_equal(idx, np.arange(0, res.n, stride))
    want = np.full(len(idx), np.nan)
    for k, i in enumerate(idx):
        on = res.contact[i]
        if on.any() and np.all(np.isfinite(cop[i])):
            want[k] = _one(cop[i], res.contact_pos[i, on, :2])
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(want).any() and (want < -1e-3).any() and (want > 1e-3).any()
    counts = res.contact[idx].sum(axis=1)
    assert {1, 2, 3, 4} <= set(counts[np.isfinite(want)].tolist())  # point, segment, polygons
    assert np.array_equal(got, want, equal_nan=True)  # the same GEOS operations, bit for bit


def test_cop_margins_of_a_walk_without_contact_are_nan():
    res = _result(20, seed=0)
    res.contact[:] = False
    _, got = cop_margins(res)
    assert np.isnan(got).all()


def test_signed_margin_equals_shapely_on_hulls_and_square_hulls():
    """The one-point form (the walk's ZMP margins, walk/metrics.py) on random point hulls of
    1-4 points and δp-square hulls, points inside and outside."""
    from centauro_gait.walk.metrics import signed_margin, square_hull

    rng = np.random.default_rng(0)
    got, want = [], []
    for i in range(600):
        feet = rng.normal(0.0, 0.3, (1 + i % 4, 2))
        pt = rng.normal(0.0, 0.3, 2)
        if i % 2:
            hull = square_hull(feet, (0.05, 0.05))
            d = hull.exterior.distance(Point(*pt))
            want.append(d if hull.covers(Point(*pt)) else -d)
        else:
            hull = None
            want.append(_one(pt, feet))
        got.append(signed_margin(pt, hull if hull is not None else _hull(feet)))
    want = np.array(want)
    assert (want > 0).any() and (want < 0).any()
    assert np.array_equal(np.array(got), want)


def _hull(feet: np.ndarray):
    return MultiPoint([tuple(f) for f in feet]).convex_hull

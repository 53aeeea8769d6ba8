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
    hull = MultiPoint([tuple(f) for f in feet]).convex_hull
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

"""``trajectory.npz`` ``zmp_shift`` of a closed-loop walk with the swing-leg ZMP model.

The closed loop plans with ``zmp_model="swing_legs"``: the model's ZMP of each knot is the
cart-table ZMP plus the swinging legs' shift d. The file carries d, the summary's ZMP margins
and the verdict are measured on zmp + zmp_shift (checked here with shapely on the written
file, not with the library's margin code); d is 0 while four feet stand. The open-loop walk
(cart-table model) has no such key.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPoint, Point

pytest.importorskip("mujoco")

TOML = """duration = 4.0
[[segment]]
start = 0.0
v = [0.0, 0.0]
[[segment]]
start = 0.5
v = [0.1, 0.0]
"""


def _walk(tmp_path, *extra):
    toml = tmp_path / "s.toml"
    toml.write_text(TOML)
    out = tmp_path / ("physics" if extra else "open")
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(toml)]
    cmd += ["--out", str(out), "--no-plots", "--quiet", *extra]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return np.load(out / "trajectory.npz"), json.loads((out / "summary.json").read_text())


def _margin(z: np.ndarray, feet: np.ndarray) -> float:
    """Signed distance of z to the boundary of the hull of ``feet`` (> 0 inside)."""
    hull = MultiPoint([tuple(f) for f in feet]).convex_hull
    d = hull.exterior.distance(Point(*z))
    return d if shapely.covers(hull, Point(*z)) else -d


@pytest.mark.scenario
def test_closed_loop_writes_the_model_shift_and_measures_margins_on_it(tmp_path):
    tr, summary = _walk(tmp_path, "--physics", "--no-gif")
    d, stance = tr["zmp_shift"], tr["stance"]
    assert d.shape == tr["zmp"].shape and np.isfinite(d).all()
    four = stance.all(axis=1)
    assert four.any() and (~four).any()
    assert np.abs(d[four]).max() == 0.0  # no leg swings: no shift
    assert np.linalg.norm(d[~four], axis=1).max() > 1e-3  # a swing moves the model's ZMP
    model = tr["zmp"] + d
    margins = [_margin(model[k], tr["feet"][k][stance[k]]) for k in range(len(model))]
    fig = summary["figures"]["min_zmp_margin_point_polygon"]
    assert fig == pytest.approx(min(margins), abs=1e-9)
    cart = [_margin(tr["zmp"][k], tr["feet"][k][stance[k]]) for k in range(len(model))]
    assert abs(min(cart) - min(margins)) > 1e-4  # the figure is not the cart-table one


def test_open_loop_walk_has_no_shift(tmp_path):
    tr, _ = _walk(tmp_path)
    assert "zmp_shift" not in tr.files and "zmp" in tr.files

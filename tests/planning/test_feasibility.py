"""Walkable or refused: the feasibility check of planning/feasibility.py at construction."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from centauro_gait import ParameterError, Params, WalkingMPC
from centauro_gait.planning.feasibility import FOUR_STANCE_MIN, check_walkable, refusal
from centauro_gait.scenario import BUILTIN, load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIO_FILES = sorted((ROOT / "examples" / "scenarios").glob("*.toml"))


def test_defaults_accepted():
    check_walkable(Params())
    WalkingMPC(Params())


@pytest.mark.parametrize("spec", sorted(BUILTIN) + [str(p) for p in SCENARIO_FILES])
def test_builtin_and_example_scenarios_accepted(spec):
    WalkingMPC(load_scenario(spec).make_params())


@pytest.mark.parametrize("support", ["hybrid", "point", "report"])
def test_no_four_stance_phase_refused_naming_beta_and_T(support):
    p = Params(beta=0.75, support=support)
    with pytest.raises(ParameterError, match=r"beta=0\.75.*four-stance.*T=3\.0"):
        WalkingMPC(p)


def test_four_stance_bound_and_its_suggestion():
    T = 3.0
    below = 0.75 + 0.99 * FOUR_STANCE_MIN / T
    msg = refusal(Params(beta=below, T=T))
    assert msg is not None and "beta" in msg and f"{FOUR_STANCE_MIN} s" in msg
    suggested = float(re.search(r"use beta >= ([0-9.]+)", msg).group(1))
    assert refusal(Params(beta=suggested, T=T)) is None
    t_min = float(re.search(r"or T >= ([0-9.]+) s", msg).group(1))
    assert refusal(Params(beta=below, T=t_min * 1.001)) is None
    assert refusal(Params(beta=0.75 + 1.01 * FOUR_STANCE_MIN / T, T=T)) is None


def test_report_off_grid_refused_and_suggestion_accepted():
    p = Params(support="report", T=3.37, beta=0.848)
    with pytest.raises(ParameterError, match=r"support='report'.*T/4 = 0\.8425 s.*dt=0\.05"):
        check_walkable(p)
    m = re.search(r"e\.g\. T=([0-9.]+), beta=([0-9.]+)", refusal(p))
    T, beta = float(m.group(1)), float(m.group(2))
    fixed = Params(support="report", T=T, beta=beta)
    assert refusal(fixed) is None
    assert math.isclose(T / 4 / 0.05, round(T / 4 / 0.05), abs_tol=1e-9)
    # the same timing is walkable with the point-contact rows (bounded between knots)
    assert refusal(Params(support="hybrid", T=3.37, beta=0.848)) is None


def test_refused_params_do_not_build_a_planner_and_leave_params_valid():
    p = Params(beta=0.75)  # a valid Params ...
    assert p.beta == 0.75
    with pytest.raises(ParameterError):
        WalkingMPC(p)  # ... that the planner refuses


@pytest.mark.parametrize("length,width", [(0.9, 0.5), (1.0, 0.45), (0.8, 0.6)])
def test_margin_at_the_inradius_of_a_stance_triangle_is_refused(length, width):
    """Independent reference: the inradius 2·area/perimeter of shapely triangles."""
    from shapely.geometry import Polygon

    p = Params(stance_length=length, stance_width=width)
    feet = p.nominal_offsets
    r = min(
        2 * tri.area / tri.length for tri in (Polygon(np.delete(feet, j, axis=0)) for j in range(4))
    )
    with pytest.raises(ParameterError, match="zmp_margin"):
        check_walkable(p.replace(zmp_margin=r + 1e-4))
    check_walkable(p.replace(zmp_margin=r - 1e-3))  # no error
    check_walkable(p.replace(zmp_margin=r + 1e-4, support="report", T=3.0, beta=0.8))

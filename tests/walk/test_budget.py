"""walk.budget: the estimate grows as measured, and check_budget refuses the issue's cases."""

from __future__ import annotations

import time

import pytest

from centauro_gait import ParameterError, Params
from centauro_gait.scenario import load_scenario, scenario_from_dict
from centauro_gait.walk import budget
from centauro_gait.walk.budget import MAX_MEMORY_MIB, MAX_TIME_S, check_budget, estimate

SEG = [{"start": 0.0, "v": [0.1, 0.0]}]


def _scenario(duration: float, **params):
    return scenario_from_dict({"duration": duration, "segment": SEG, "params": params})


@pytest.mark.parametrize("name", ["report", "report-push"])
def test_builtin_scenarios_pass(name):
    s = load_scenario(name)
    b = check_budget(s, s.make_params())
    assert b.knots == 1200
    assert b.memory_mib < MAX_MEMORY_MIB / 4 and b.time_s < 60


@pytest.mark.parametrize(
    "duration, params, words",
    [
        (1e6, {}, ["duration = 1e+06 s", "memory > 2 GiB", "time > 1 h", "--force"]),
        (60.0, {"M": 1000, "M_P": 34}, ["M = 1000", "M_P = 34", "memory > 2 GiB", "MiB"]),
    ],
)
def test_issue_cases_refused_fast_with_one_line(duration, params, words):
    s = _scenario(duration, **params)
    t0 = time.perf_counter()
    with pytest.raises(ParameterError) as err:
        check_budget(s, s.make_params())
    assert time.perf_counter() - t0 < 0.5
    msg = str(err.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_force_returns_the_estimate():
    s = _scenario(1e6)
    b = check_budget(s, s.make_params(), force=True)
    assert b == estimate(s, s.make_params())
    assert b.memory_mib > MAX_MEMORY_MIB and b.time_s > MAX_TIME_S


def test_memory_follows_the_model_by_hand():
    """Knots and structure bytes recomputed from the documented formula (independent sum)."""
    p = Params(M=40, M_P=3)
    s = _scenario(3.0, M=40, M_P=3)
    b = estimate(s, p)
    knots = 60
    n = 4 * 40 + 12 + 8 * 3
    struct = 60 * (budget.STRUCT_MN * 40 * n + budget.STRUCT_N * n)
    expect = budget.BASE_MIB + (knots * budget.KNOT_BYTES + struct) / 2**20
    assert b.knots == knots and b.structures == 60
    assert b.memory_mib == pytest.approx(expect, rel=1e-12)


def test_estimate_grows_with_duration_horizon_and_partitions():
    base = estimate(_scenario(60.0), Params())
    longer = estimate(_scenario(600.0), Params())
    assert longer.memory_mib > base.memory_mib and longer.time_s > 9 * base.time_s / 2
    p40 = Params(M=40, M_P=2)
    assert estimate(_scenario(60.0), p40).memory_mib > base.memory_mib
    adaptive = estimate(_scenario(60.0), Params(partition="adaptive"))
    assert adaptive.structures == 2 * base.structures


def test_limit_is_between_measured_horizons():
    """M = 120 (measured 1.66 GiB peak) passes, M = 160 (2.46 GiB of structures) is refused."""
    s = _scenario(60.0)
    check_budget(s, Params(M=120, M_P=5))
    with pytest.raises(ParameterError, match="M = 160"):
        check_budget(s, Params(M=160, M_P=6))

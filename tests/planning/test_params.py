from dataclasses import fields
from typing import Literal, get_args, get_origin, get_type_hints

import numpy as np
import pytest

from centauro_gait import ParameterError, Params
from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.planning.params import (
    ADAPTIVE_RULES,
    DESIGNATIONS,
    PARTITION_MODES,
    RECOVERIES,
    STRIDE_MODES,
    SUPPORTS,
    ZMP_MODELS,
    AdaptiveRule,
    Designation,
    Partition,
    Recovery,
    StrideMode,
    Support,
    ZmpModel,
)


def test_table1_defaults():
    p = Params()
    assert (p.M, p.M_P, p.dt, p.T, p.beta) == (20, 2, 0.05, 3.0, 0.8)
    assert p.delta_p == (0.05, 0.05)
    assert p.footspan_lr_min == (-0.3, 0.3) and p.footspan_lr_max == (0.3, 0.7)
    assert p.footspan_fb_min == (0.6, -0.2) and p.footspan_fb_max == (1.2, 0.2)
    assert (p.w_acc, p.w_vel, p.w_footstep) == (1.0, (100.0, 1000.0), 1000.0)
    assert p.alpha == 0.5 and p.partition == "front-back"


def test_n_variables_is_108():
    # 4M auxiliary jerks + 12 initial auxiliary states + 2*4*M_P predicted footholds
    assert Params().n_variables == 4 * 20 + 12 + 2 * 4 * 2 == 108


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.7])
@pytest.mark.parametrize("partition", ["front-back", "left-right"])
def test_nominal_stance_within_footspan_and_alpha_weighted(alpha, partition):
    p = Params(alpha=alpha, partition=partition)
    nom = p.nominal_offsets
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = p.footspan_bounds(idx)
        d = nom[i] - nom[j]
        assert np.all(d >= lo - 1e-12) and np.all(d <= hi + 1e-12)
    (a1, a2), (b1, b2) = p.partition_legs
    centre = alpha * 0.5 * (nom[a1] + nom[a2]) + (1 - alpha) * 0.5 * (nom[b1] + nom[b2])
    np.testing.assert_allclose(centre, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"alpha": 1.0}, "alpha"),
        ({"alpha": 0.0}, "alpha"),
        ({"beta": 0.7}, "beta"),
        ({"beta": 1.0}, "beta"),
        ({"dt": -0.05}, "dt"),
        ({"T": 0.0}, "T"),
        ({"h": 0.0}, "h"),
        ({"mass": -1.0}, "mass"),
        ({"partition": "diagonal"}, "partition"),
        ({"w_footstep": -1.0}, "w_footstep"),
        ({"M": 0}, "M"),
        ({"M_P": 0}, "M_P"),
        ({"h": float("nan")}, "h"),
        ({"footspan_lr_max": (0.3, 0.4)}, "footspan_lr"),
        ({"delta_p": (0.05, 0.0)}, "delta_p"),
        ({"designation": "linear"}, "designation"),
        ({"designation_inset": 0.6}, "designation_inset"),
        ({"designation_inset": -0.1}, "designation_inset"),
        ({"designation_inset": float("nan")}, "designation_inset"),
    ],
)
def test_bad_parameters_are_named(changes, needle):
    with pytest.raises(ParameterError, match=needle):
        Params(**changes)


def test_unknown_parameter_is_named():
    with pytest.raises(ParameterError, match="bogus"):
        Params().replace(bogus=1)


def test_derived_inset_grows_with_the_margin_and_the_squares():
    base = Params()
    assert 0.0 < base.inset < 0.5
    assert Params(zmp_margin=0.03).inset > base.inset
    assert Params(delta_p=(0.08, 0.08)).inset > base.inset
    # along the walking direction: the point (hybrid, point) or the square (report)
    assert 0.0 < base.inset_along < base.inset
    assert Params(delta_p=(0.08, 0.08)).inset_along == base.inset_along
    assert Params(zmp_margin=0.03).inset_along > base.inset_along
    assert Params(support="report").inset_along == Params(support="report").inset
    assert Params(designation_inset=0.3).inset_along == 0.3
    assert Params(designation_inset=0.3).inset == 0.3
    assert Params(zmp_margin=0.2).inset == 0.5  # clipped


# ------------------------------------------------------------ modes and validation rules
MODES = {
    "partition": (Partition, PARTITION_MODES),
    "adaptive_rule": (AdaptiveRule, ADAPTIVE_RULES),
    "designation": (Designation, DESIGNATIONS),
    "support": (Support, SUPPORTS),
    "recovery": (Recovery, RECOVERIES),
    "stride_mode": (StrideMode, STRIDE_MODES),
    "zmp_model": (ZmpModel, ZMP_MODELS),
}


def test_every_string_field_is_a_literal_mode_written_once():
    hints = get_type_hints(Params)
    string_fields = {f.name for f in fields(Params) if isinstance(getattr(Params(), f.name), str)}
    assert string_fields == set(MODES)
    for name, (alias, values) in MODES.items():
        assert hints[name] is alias and get_origin(alias) is Literal
        assert get_args(alias) == values


@pytest.mark.parametrize("name", sorted(MODES))
def test_every_mode_value_is_accepted_and_others_refused(name):
    alias, _ = MODES[name]
    for value in get_args(alias):
        assert getattr(Params(**{name: value}), name) == value
    for bad in ("bogus", "", None, 1, True, ("front-back",)):
        with pytest.raises(ParameterError) as exc:
            Params(**{name: bad})
        msg = str(exc.value)
        assert msg.startswith(f"{name} must be one of ")
        assert all(repr(v) in msg for v in get_args(alias)), msg


#: One refused value per field (and the text the message must hold besides the field's name).
REFUSED = [
    ("M", 0, "integer >= 1"),
    ("M_P", 0, "integer >= 1"),
    ("dt", 0.0, "> 0"),
    ("delta_p", (0.05, -0.01), "> 0 on both axes"),
    ("footspan_lr_min", (0.4, 0.3), "footspan_lr_min must be <= footspan_lr_max"),
    ("footspan_lr_max", (0.3, 0.4), "exclude the nominal stance"),
    ("footspan_fb_min", (0.6, 0.3), "footspan_fb_min must be <= footspan_fb_max"),
    ("footspan_fb_max", (0.8, 0.2), "exclude the nominal stance"),
    ("T", -3.0, "> 0"),
    ("beta", 0.74, "[0.75, 1)"),
    ("w_acc", -1.0, ">= 0"),
    ("w_vel", (100.0, -1.0), ">= 0 on both axes"),
    ("w_footstep", -1.0, ">= 0"),
    ("w_jerk", float("inf"), "finite"),
    ("w_zmp_aux", -0.1, ">= 0"),
    ("w_aux_jerk", "0.1", "a number"),
    ("w_foot_reg", -1, ">= 0"),
    ("w_terminal", -1.0, ">= 0"),
    ("h", 0.0, "> 0"),
    ("g", -9.81, "> 0"),
    ("alpha", 1.0, "(0, 1)"),
    ("partition", "diagonal", "one of"),
    ("adaptive_rule", "fastest", "one of"),
    ("adaptive_ratio", 0.9, ">= 1"),
    ("stance_length", 0.0, "> 0"),
    ("stance_width", -0.5, "> 0"),
    ("v_min_step", -0.001, ">= 0"),
    ("designation", "linear", "one of"),
    ("designation_inset", 0.51, "[0, 0.5]"),
    ("gait_commit_slots", -1, "integer >= 0"),
    ("footstep_lead", 1, "true or false"),
    ("footstep_cost_on_fixed", "yes", "true or false"),
    ("support", "square", "one of"),
    ("zmp_margin", 0.25, "[0, 0.25)"),
    ("zmp_between_knots", None, "true or false"),
    ("zmp_model", "whole_body", "one of"),
    ("swing_leg_moment", -1.0, ">= 0"),
    ("swing_leg_mass", -1.0, ">= 0"),
    ("swing_height", 0.0, "> 0"),
    ("recovery", "on", "one of"),
    ("w_slack", -1.0, ">= 0"),
    ("w_slack_l1", float("nan"), "finite"),
    ("mass", 0.0, "> 0"),
    ("v_max", (0.2, 0.0), "> 0 on both axes"),
    ("stride_mode", "slow", "one of ['speed', 'fixed']"),
    ("T_min", 0.0, "> 0"),
    ("wz_max", 0.0, "> 0"),
    ("wz_acc_max", -1.0, "> 0"),
]


def test_the_refused_table_covers_every_field():
    assert [name for name, _, _ in REFUSED] == Params.field_names()


@pytest.mark.parametrize("name, value, allowed", REFUSED, ids=[r[0] for r in REFUSED])
def test_each_field_refused_with_its_name_and_what_is_allowed(name, value, allowed):
    with pytest.raises(ParameterError) as exc:
        Params(**{name: value})
    msg = str(exc.value)
    assert name in msg and allowed in msg, msg


@pytest.mark.parametrize(
    "changes, text",
    [
        ({"M": 5}, "horizon M*dt = 0.25 s is too short"),
        ({"dt": 0.8, "M": 20, "M_P": 7}, "dt must be <= T/4"),
        ({"beta": 0.99, "T": 3.0}, "need (1-beta)*T >= dt"),
        ({"M": 40, "T": 1.0, "M_P": 1}, "M_P must be >= 5"),
        ({"w_jerk": 0.0, "w_aux_jerk": 0.0}, "w_jerk or w_aux_jerk must be > 0"),
        ({"partition": "adaptive", "alpha": 0.4}, "partition='adaptive' needs alpha = 0.5"),
        ({"stance_width": 0.02, "zmp_margin": 0.01}, "zmp_margin must be in [0, 0.01)"),
        ({"stance_length": 1.5}, "footspan_fb_min/footspan_fb_max"),
    ],
)
def test_cross_field_checks_name_the_condition(changes, text):
    with pytest.raises(ParameterError) as exc:
        Params(**changes)
    assert text in str(exc.value)


@pytest.mark.parametrize("name", ["M", "M_P", "gait_commit_slots"])
@pytest.mark.parametrize("value", [2.5, True, "3", (3,), None])
def test_integer_fields_refuse_non_integers(name, value):
    with pytest.raises(ParameterError, match=name):
        Params(**{name: value})


def test_whole_floats_of_integer_fields_become_int():
    p = Params(M=20.0, M_P=3.0, gait_commit_slots=2.0)
    assert (p.M, p.M_P, p.gait_commit_slots) == (20, 3, 2)
    assert all(type(v) is int for v in (p.M, p.M_P, p.gait_commit_slots))
    assert Params(M=20.0) == Params() and p.n_variables == 4 * 20 + 12 + 8 * 3
    with pytest.raises(ParameterError, match="M must be an integer >= 1, got 20.5"):
        Params(M=20.5)


@pytest.mark.parametrize("name", ["dt", "h", "designation_inset", "zmp_margin", "T"])
def test_a_tuple_in_a_scalar_field_is_a_parameter_error(name):
    # before the rules table this raised TypeError from a comparison
    with pytest.raises(ParameterError, match=f"{name} must be a number"):
        Params(**{name: (0.1, 0.2)})


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"M": 30, "M_P": 3},
        {"dt": 0.1, "M": 10},
        {"partition": "left-right", "alpha": 0.4},
        {"partition": "adaptive", "adaptive_rule": "direction", "adaptive_ratio": 1.0},
        {"support": "point", "recovery": "off", "designation": "ramp"},
        {"designation_inset": 0.0},
        {"designation_inset": 0.5},
        {"beta": 0.75, "zmp_margin": 0.0},
        {"w_jerk": 0.0},
        {"w_aux_jerk": 0.0},
        {"delta_p": [0.08, 0.06], "w_vel": np.array([10.0, 20.0]), "v_max": (1, 1)},
        {"footstep_lead": False, "footstep_cost_on_fixed": False, "zmp_between_knots": False},
        {"stance_length": 0.6, "stance_width": 0.3, "zmp_margin": 0.149},
    ],
)
def test_valid_inputs_give_the_same_params(changes):
    p = Params(**changes)
    expected = Params().to_dict()
    for k, v in changes.items():
        expected[k] = [float(x) for x in v] if k in _PAIRS else v
    assert p.to_dict() == expected
    assert Params().replace(**changes) == p


_PAIRS = ("delta_p", "w_vel", "v_max")


# ------------------------------------------------------------ unknown keys and pairs
def test_a_misspelt_parameter_gets_did_you_mean_on_one_line():
    with pytest.raises(ParameterError) as exc:
        Params().replace(zmp_margni=0.01, xyzzy=1)
    msg = str(exc.value)
    assert msg.startswith("unknown key(s) 'xyzzy', 'zmp_margni' (did you mean 'zmp_margin'?)")
    assert msg.count("did you mean") == 1 and "\n" not in msg
    assert f"allowed: {sorted(Params.field_names())}" in msg


@pytest.mark.parametrize("value", [[[0.05, 0.05]], [0.05], [0.05, 0.05, 0.05], "ab", None])
def test_a_pair_must_be_flat_two_numbers(value):
    with pytest.raises(ParameterError, match=r"delta_p must be a pair \[x, y\] of numbers"):
        Params(delta_p=value)


@pytest.mark.parametrize(
    "name, value", [("M", 20.5), ("M_P", 2.000001), ("gait_commit_slots", 1.5)]
)
def test_integer_fields_refuse_fractions(name, value):
    with pytest.raises(ParameterError, match=f"{name} must be an integer"):
        Params(**{name: value})


def test_whole_floats_become_integers():
    p = Params(M=40.0, M_P=3.0, gait_commit_slots=2.0)
    assert (p.M, p.M_P, p.gait_commit_slots) == (40, 3, 2)
    assert all(type(v) is int for v in (p.M, p.M_P, p.gait_commit_slots))


def test_across_inset_follows_each_systems_share():
    """The global point moved by a pair's λ lies share · λ · h from the stance diagonal: with
    ``inset_across`` both systems' points sit at the same depth, the square's margin (the
    lighter one's, as ``inset``); at α = ½ and for a given ``designation_inset`` it is ``inset``."""
    import math

    for alpha in (0.4, 0.6):
        p = Params(partition="left-right", alpha=alpha)
        L, W = p.stance_length, p.stance_width
        h = L * W / math.hypot(L, W)
        need = p.zmp_margin + 0.5 * (p.delta_p[0] * W + p.delta_p[1] * L) / math.hypot(L, W)
        for share in (alpha, 1 - alpha):
            assert share * p.inset_across(share) * h == pytest.approx(need, rel=1e-12)
        assert p.inset_across(min(alpha, 1 - alpha)) == pytest.approx(p.inset, rel=1e-12)
        assert p.inset_across(max(alpha, 1 - alpha)) < p.inset
    assert Params().inset_across(0.5) == Params().inset
    assert Params(alpha=0.4, designation_inset=0.3).inset_across(0.6) == 0.3

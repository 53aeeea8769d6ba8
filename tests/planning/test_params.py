import numpy as np
import pytest

from centauro_gait import ParameterError, Params
from centauro_gait.legs import FOOTSPAN_PAIRS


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
    assert Params(designation_inset=0.3).inset == 0.3
    assert Params(zmp_margin=0.2).inset == 0.5  # clipped

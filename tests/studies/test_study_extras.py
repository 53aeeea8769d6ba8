"""Study files: bundles (several factors per grid value), whole walks as a factor, the
``random_walks`` generator and extra metrics (``[study] metrics``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from centauro_gait.exceptions import ScenarioError
from centauro_gait.studies.study import study_from_text
from centauro_gait.studies.tasks import case_spec, walk_row

from .test_study_file import BASE

BUNDLES = (
    """
[study]
metrics = ["walk_figures"]
[grid]
planner = ["joint", "fixed"]
mode = [
    {label = "fb", "params.partition" = "front-back"},
    {label = "ad", params = {partition = "adaptive", adaptive_rule = "direction"}},
]
walk = [
    {label = "short", scenario = {duration = 2.0, segment = [{start = 0.0, v = [0.0, 0.0]}]}},
    {label = "side", scenario = {duration = 3.0, push = [
        {start = 1.5, duration = 0.2, force = [0.0, 30.0]}], segment = [
        {start = 0.0, v = [0.0, 0.0]}, {start = 1.0, v = [0.0, 0.05]}]}},
]
"""
    + BASE
)


def test_bundles_set_their_factors_together_and_label_the_rows():
    study = study_from_text(BUNDLES)
    assert len(study.cases) == 2 * 2 * 2 and study.metrics == ("walk_figures",)
    for c in study.cases:
        assert c.values["label.mode"] in ("fb", "ad")
        assert c.values["label.walk"] in ("short", "side")
        params = c.scenario["params"]
        if c.values["label.mode"] == "fb":
            assert params == {"partition": "front-back"}
        else:
            assert params == {"partition": "adaptive", "adaptive_rule": "direction"}
        if c.values["label.walk"] == "short":  # the base's walk replaced whole (no push kept)
            assert c.scenario["duration"] == 2.0 and "push" not in c.scenario
            assert len(c.scenario["segment"]) == 1
        else:
            assert c.scenario["push"][0]["force"] == [0.0, 30.0]
        cols = case_spec(c, "walks", study.metrics).columns()
        assert cols["label.mode"] == c.values["label.mode"] and "metrics" in cols


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ('mode = [{label = "x"}]', "at least one factor"),
        ('mode = [{"params.nope" = 1}]', "params.nope"),
        ("walk = [{scenario = {segment = []}}]", "duration"),
        ("walk = [{scenario = {duration = 2.0, segment = [], spin = 1}}]", "spin"),
    ],
)
def test_bad_bundles_are_refused(grid, message):
    with pytest.raises(ScenarioError, match=message):
        study_from_text(f"[grid]\n{grid}\n" + BASE)


def test_unknown_metrics_are_refused():
    with pytest.raises(ScenarioError, match="unknown metrics 'nope'"):
        study_from_text('[study]\nmetrics = ["nope"]\n' + BASE)


def test_walk_figures_metrics_are_those_of_the_walk():
    """The metrics column holds walk_figures of the walk (here the runner called directly)."""
    from centauro_gait.scenario import scenario_from_dict
    from centauro_gait.walk.metrics import walk_figures
    from centauro_gait.walk.runner import run_scenario

    study = study_from_text(BUNDLES)
    case = next(c for c in study.cases if c.values["label.walk"] == "side")
    row = walk_row(case_spec(case, "walks", study.metrics))
    got = json.loads(row["metrics"])["walk_figures"]
    ref = walk_figures(run_scenario(scenario_from_dict(case.scenario), planner=case.planner))
    assert got["tracking"] == json.loads(json.dumps(ref["tracking"]))
    for key in ("knots", "min_zmp_margin_point_polygon", "knots_outside_point_polygon"):
        assert got[key] == ref[key]


RANDOM = (
    """
[study]
seed = SEED
[random]
n = 30
scenario = {generator = "random_walks"}
"""
    + BASE
)


def test_random_walks_generator_is_seeded_and_varied():
    a = study_from_text(RANDOM.replace("SEED", "5"))
    b = study_from_text(RANDOM.replace("SEED", "5"))
    c = study_from_text(RANDOM.replace("SEED", "6"))
    assert [x.scenario for x in a.cases] == [x.scenario for x in b.cases]
    assert [x.scenario for x in a.cases] != [x.scenario for x in c.cases]
    walks = [x.scenario for x in a.cases]
    assert all(10.0 <= w["duration"] <= 14.0 for w in walks)
    assert {len(w["segment"]) for w in walks} > {1}
    assert all(len(w["push"]) <= 3 for w in walks)
    forces = [np.hypot(*p["force"]) for w in walks for p in w["push"]]
    assert forces and min(forces) >= 19.9 and max(forces) <= 150.1
    # every third draw has random parameters, the others none
    assert [("params" in w) for w in walks] == [j % 3 == 2 for j in range(30)]


def test_generator_only_draws_a_scenario():
    with pytest.raises(ScenarioError, match="generator"):
        study_from_text('[random]\nn = 2\nvx = {generator = "random_walks"}\n' + BASE)
    with pytest.raises(ScenarioError, match="must be one of"):
        study_from_text('[random]\nn = 2\nscenario = {generator = "nope"}\n' + BASE)

"""Scenarios: TOML files, their shape and file errors, and the built-in ones."""

from pathlib import Path

import numpy as np
import pytest

from centauro_gait import ParameterError, Params, Push, Scenario, ScenarioError, Segment
from centauro_gait.scenario import BUILTIN, load_scenario, scenario_from_dict

GOOD = """\
duration = 12.0
name = "good"
[params]
partition = "left-right"
alpha = 0.4
M = 30.0
M_P = 3
[[segment]]
start = 0.0
v = [0.1, 0.0]
[[segment]]
start = 4.0
v = [0.0, 0.05]
[[push]]
start = 6.0
duration = 0.3
force = [0.0, -60.0]
"""

SEG = [{"start": 0.0, "v": [0.1, 0.0]}]


def _write(tmp_path: Path, text: str | bytes, name: str = "s.toml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def test_a_valid_file_gives_the_scenario(tmp_path):
    sc = load_scenario(_write(tmp_path, GOOD))
    assert sc == Scenario(
        name="good",
        duration=12.0,
        segments=(Segment(0.0, (0.1, 0.0)), Segment(4.0, (0.0, 0.05))),
        pushes=(Push(6.0, 0.3, (0.0, -60.0)),),
        params={"partition": "left-right", "alpha": 0.4, "M": 30.0, "M_P": 3},
    )
    p = sc.make_params()
    assert p == Params(partition="left-right", alpha=0.4, M=30, M_P=3)
    assert type(p.M) is int
    np.testing.assert_array_equal(sc.v_ref(5.0), [0.0, 0.05])
    np.testing.assert_allclose(sc.push_force(6.0, 6.1), [0.0, -60.0])
    assert [(a, b) for a, b, _ in sc.segment_bounds()] == [(0.0, 4.0), (4.0, 12.0)]


def test_the_file_stem_is_the_default_name(tmp_path):
    text = GOOD.replace('name = "good"\n', "")
    assert load_scenario(_write(tmp_path, text, "walk-7.toml")).name == "walk-7"


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_builtin_scenarios(name):
    sc = load_scenario(name)
    assert sc.name == name and sc.duration == 60.0 and sc.segments[0].start == 0.0
    assert len(sc.pushes) == (1 if name == "report-push" else 0)
    assert sc.make_params() == Params()


@pytest.mark.parametrize(
    "path", sorted(Path(__file__).parents[1].glob("examples/scenarios/*.toml"))
)
def test_example_scenarios_load(path):
    assert isinstance(load_scenario(path).make_params(), Params)


# ------------------------------------------------------------------ file errors
def _file_error(spec) -> str:
    with pytest.raises(ScenarioError) as exc:
        load_scenario(spec)
    assert not isinstance(exc.value, ParameterError)
    assert exc.value.__cause__ is None or isinstance(exc.value.__cause__, ScenarioError)
    return str(exc.value)


def test_a_missing_file(tmp_path):
    msg = _file_error(tmp_path / "nope.toml")
    assert "nope.toml" in msg and "not found" in msg and "report" in msg


def test_a_directory(tmp_path):
    msg = _file_error(tmp_path)
    assert msg.startswith(f"{tmp_path}: ") and "directory" in msg


def test_a_file_not_in_utf8(tmp_path):
    path = _write(tmp_path, "duration = 5.0\n# caf\xe9\n".encode("latin-1"))
    msg = _file_error(path)
    assert msg.startswith(f"{path}: ") and "UTF-8" in msg


def test_invalid_toml(tmp_path):
    path = _write(tmp_path, "duration = = 5\n")
    msg = _file_error(path)
    assert msg.startswith(f"{path}: ") and "not valid TOML" in msg


def test_a_bad_parameter_in_a_file_names_the_file_and_the_parameter(tmp_path):
    path = _write(tmp_path, GOOD.replace("alpha = 0.4", "alpha = 2.0"))
    msg = _file_error(path)
    assert msg.startswith(f"{path}: [params]: alpha must be in the open interval (0, 1)")


# ------------------------------------------------------------------ shape mistakes
@pytest.mark.parametrize(
    "text, needle",
    [
        ("push = 5\n", "'push' must be an array of tables [[push]]"),
        ("[push]\nstart = 1.0\nduration = 0.3\nforce = [0, 1]\n", "'push' must be an array"),
        ("push = [5]\n", "push[0] must be a table"),
        ("[[push]]\nstart = 1.0\nforce = [0, 1]\n", "push[0] needs 'duration'"),
        ("params = [1]\n", "'params' must be a table [params]"),
        ("name = 5\n", "'name' must be a string"),
        ("[[push]]\nstart = 1.0\nduration = 0.3\nforce = 3\n", "push[0].force must be a list"),
    ],
)
def test_shape_mistakes_name_the_key(tmp_path, text, needle):
    body = "duration = 5.0\n" + text + "[[segment]]\nstart = 0.0\nv = [0.1, 0.0]\n"
    if text.startswith("["):  # a table header: the other keys go before it
        body = "duration = 5.0\nsegment = [{start = 0.0, v = [0.1, 0.0]}]\n" + text
    assert needle in _file_error(_write(tmp_path, body))


@pytest.mark.parametrize(
    "data, needle",
    [
        ({"duration": 5, "segment": 5}, "'segment' must be an array of tables [[segment]]"),
        ({"duration": 5, "segment": {"start": 0.0, "v": [0, 0]}}, "'segment' must be an array"),
        ({"duration": 5, "segment": []}, "at least one [[segment]]"),
        ({"duration": 5, "segment": [5]}, "segment[0] must be a table"),
        ({"duration": 5, "segment": [{"v": [0, 0]}]}, "segment[0] needs 'start'"),
        ({"duration": 5, "segment": SEG, "push": {}}, "'push' must be an array"),
        ({"duration": 5, "segment": SEG, "params": 0}, "'params' must be a table"),
        ({"duration": 5, "segment": SEG, "name": ["a"]}, "'name' must be a string"),
        ({"duration": "5", "segment": SEG}, "duration must be a finite number"),
        ({"duration": 5, "segment": [{"start": 0.0, "v": [0, True]}]}, "segment[0].v[1]"),
        ({"duration": 5, "segment": SEG + [{"start": 5.0, "v": [0, 0]}]}, "not before duration"),
        ({"duration": 5, "segment": SEG, "params": {"M": 20.5}}, "[params]: M must be an integer"),
        ([1, 2], "a scenario must be a table"),
    ],
)
def test_bad_dicts_name_the_key(data, needle):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(data)
    assert needle in str(exc.value)


def test_absent_or_none_optional_tables_are_empty():
    for extra in ({}, {"push": None, "params": None, "name": None}, {"push": [], "params": {}}):
        sc = scenario_from_dict({"duration": 5, "segment": SEG, **extra}, name="n")
        assert (sc.name, sc.pushes, sc.params) == ("n", (), {})

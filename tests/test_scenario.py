"""Scenarios: TOML files, their shape and file errors, and the built-in ones."""

import dataclasses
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
    assert "(at line 1, column 12)" in msg  # tomllib's position, kept


@pytest.mark.parametrize(
    "text, line",
    [
        ("duration = 5.0\n[params]\nalpha = 2.0\n", 3),
        ("# a comment\nduration = -1\n", 2),
        (
            "duration = 5.0\n[[segment]]\nstart = 0.0\nv = [0, 0]\n[[segment]]\nstart = 1\n"
            "v = [1]\n",
            7,
        ),
        (
            "duration = 5.0\n[[segment]]\nstart = 0.0\nv = [0, 0]\n\n[[push]]\nstart = 9.0\n"
            "duration = 0.3\nforce = [0, 1]\n",
            7,
        ),
        ("duration = 5.0\n[[segment]]\nstart = 0.0\nv = [0, 0]\n[params]\n\nalfa = 1\n", 7),
    ],
)
def test_a_bad_value_in_a_file_gives_its_line(tmp_path, text, line):
    path = _write(tmp_path, text)
    msg = _file_error(path)
    assert msg.startswith(f"{path}: line {line}: "), msg
    assert text.split("\n")[line - 1].split("=")[0].strip() in msg  # the key it names


@pytest.mark.parametrize(
    "text, needle",
    [
        ("duration = = 5\n", "(at line 1, column 12)"),
        ("duration = 5.0\n[params\n", "(at line 2, column 8)"),
        ("duration = 5.0\n[params]\nalfa = 1\n", "line 3: unknown key(s) 'alfa'"),
        ("duration = 0\n", "line 1: duration must be > 0.0 (s), got 0"),
    ],
)
def test_the_cli_gives_one_line_and_exit_2_for_a_bad_file(tmp_path, text, needle):
    import subprocess
    import sys

    import centauro_gait

    path = _write(tmp_path, text, "bad.toml")
    env = {"PYTHONPATH": str(Path(centauro_gait.__file__).parents[1]), "PATH": "/usr/bin:/bin"}
    res = subprocess.run(
        [sys.executable, "-c", "from centauro_gait.cli import main; raise SystemExit(main())",
         "walk", "--scenario", str(path), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().split("\n")
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert str(path) in lines[0] and needle in lines[0], lines[0]
    out = tmp_path / "out"
    assert not out.exists() or not any(out.iterdir())  # no run file written


def test_a_bad_parameter_in_a_file_names_the_file_and_the_parameter(tmp_path):
    path = _write(tmp_path, GOOD.replace("alpha = 0.4", "alpha = 2.0"))
    msg = _file_error(path)
    assert msg.startswith(f"{path}: line 5: [params]: alpha must be in the open interval (0, 1)")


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
        (
            {"duration": 5, "segment": SEG + [{"start": 5.0, "v": [0, 0]}]},
            "is not before the end of the walk",
        ),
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


# ------------------------------------------------------------------ times of pushes and segments
def _push(start, duration, force=(0.0, 50.0)):
    return {"start": start, "duration": duration, "force": list(force)}


@pytest.mark.parametrize("start", [5.0, 5.01, 100.0])
def test_a_push_at_or_after_the_end_is_refused(start):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(
            {"duration": 5, "segment": SEG, "push": [_push(1.0, 0.3), _push(start, 0.3)]}
        )
    msg = str(exc.value)
    assert msg.startswith("push[1].start = ") and "duration = 5 s" in msg and "[0, duration)" in msg


@pytest.mark.parametrize("length", [0.0, -0.3])
def test_a_push_without_positive_duration_is_refused(length):
    with pytest.raises(ScenarioError, match=r"push\[0\]\.duration must be > 0"):
        scenario_from_dict({"duration": 5, "segment": SEG, "push": [_push(1.0, length)]})


def test_a_push_past_the_end_acts_until_the_end_and_overlapping_pushes_add():
    sc = scenario_from_dict(
        {
            "duration": 5,
            "segment": SEG,
            "push": [_push(4.9, 1.0, (10.0, 0.0)), _push(4.0, 1.0, (0.0, 20.0)), _push(4.5, 0.2)],
        }
    )
    # the knot [4.9, 4.95): the first two whole, the third (4.5-4.7) not at all
    assert np.allclose(sc.push_force(4.9, 4.95), [10.0, 20.0])
    # [4.6, 4.8): the second whole, the third half of the window (4.6-4.7), the first none
    assert np.allclose(sc.push_force(4.6, 4.8), [0.0, 20.0 + 25.0])
    assert np.allclose(sc.push_force(5.0, 5.05), [10.0, 0.0])  # never reached: the walk ends


@pytest.mark.parametrize(
    "duration, params, where",
    [(0.01, {}, "the default dt = 0.05 s"), (0.09, {"dt": 0.1, "M": 10}, "[params] dt = 0.1 s")],
)
def test_a_duration_shorter_than_dt_is_refused(duration, params, where):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict({"duration": duration, "segment": SEG, "params": params})
    assert f"duration = {duration:g} s is shorter than {where}" in str(exc.value)


def test_a_duration_of_one_step_is_accepted():
    assert scenario_from_dict({"duration": 0.05, "segment": SEG}).duration == 0.05


@pytest.mark.parametrize(
    "starts, needle",
    [
        ((0.0, 2.0, 2.0), "segment[2].start = 2 s must be greater than segment[1].start = 2 s"),
        ((0.0, 3.0, 2.0), "segment[2].start = 2 s must be greater than segment[1].start = 3 s"),
        ((0.0, 6.0), "segment[1].start = 6 s is not before the end of the walk (duration = 5 s)"),
        ((0.0, 5.0), "segment[1].start = 5 s is not before the end of the walk"),
        ((0.5,), "segment[0].start must be 0.0"),
    ],
)
def test_segment_starts_strictly_increasing_inside_the_walk(starts, needle):
    seg = [{"start": s, "v": [0.1, 0.0]} for s in starts]
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict({"duration": 5, "segment": seg})
    assert needle in str(exc.value)


# ------------------------------------------------------------------ misspelt keys
@pytest.mark.parametrize(
    "text, bad, meant",
    [
        ("duration = 5.0\nduraton = 5.0\n", "duraton", "duration"),
        ("duration = 5.0\nsegmnet = 1\n", "segmnet", "segment"),
        ("duration = 5.0\n[params]\nzmp_margni = 0.01\n", "zmp_margni", "zmp_margin"),
        ("duration = 5.0\n[params]\nMP = 3\n", "MP", "M_P"),
        (
            "duration = 5.0\n[[push]]\nstart = 1.0\nduraton = 0.3\nforce = [0, 1]\n",
            "duraton",
            "duration",
        ),
        ("duration = 5.0\n[[segment]]\nstrat = 1.0\nv = [0, 1]\n", "strat", "start"),
    ],
)
def test_a_misspelt_key_gets_did_you_mean_and_the_allowed_ones(tmp_path, text, bad, meant):
    if "[[segment]]" not in text:
        text = text.replace(
            "duration = 5.0\n", "duration = 5.0\nsegment = [{start = 0.0, v = [0, 0]}]\n", 1
        )
    path = _write(tmp_path, text)
    msg = _file_error(path)
    line = next(i for i, ln in enumerate(text.split("\n"), 1) if ln.startswith(f"{bad} ="))
    assert msg.startswith(f"{path}: line {line}: unknown key(s) '{bad}' (did you mean '{meant}'?)")
    assert "\n" not in msg
    if "[params]" in text:  # every field: not listed when every unknown key has a guess
        n = len(dataclasses.fields(Params))
        assert f"; allowed: the {n} fields of Params" in msg and "'w_jerk'" not in msg
    else:
        assert "; allowed: [" in msg


def test_a_params_key_without_a_guess_gets_the_list():
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict({"duration": 5, "segment": SEG, "params": {"xyzzy": 1, "alfa": 1}})
    assert "(did you mean 'alpha'?)" in str(exc.value) and "'w_jerk'" in str(exc.value)


def test_a_key_far_from_every_allowed_one_gets_no_guess():
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict({"duration": 5, "segment": SEG, "xyzzy": 1})
    assert "did you mean" not in str(exc.value) and "'xyzzy'" in str(exc.value)


# ------------------------------------------------------------------ pushes known to the controller
def test_a_push_is_unknown_unless_it_says_known(tmp_path):
    data = {
        "duration": 5,
        "segment": SEG,
        "push": [_push(1.0, 0.3, (0.0, -60.0)), {**_push(2.0, 0.3, (40.0, 0.0)), "known": True}],
    }
    sc = scenario_from_dict(data)
    assert [p.known for p in sc.pushes] == [False, True]
    np.testing.assert_allclose(sc.push_force(1.0, 1.1, known_only=True), [0.0, 0.0])
    np.testing.assert_allclose(sc.push_force(1.0, 1.1), [0.0, -60.0])
    np.testing.assert_allclose(sc.push_force(2.0, 2.1, known_only=True), [40.0, 0.0])


@pytest.mark.parametrize("value", ["yes", 1, "true"])
def test_known_must_be_a_bool(value):
    data = {"duration": 5, "segment": SEG, "push": [{**_push(1.0, 0.3), "known": value}]}
    with pytest.raises(ScenarioError, match=r"push\[0\]\.known must be true or false"):
        scenario_from_dict(data)


def test_a_misspelt_known_gets_did_you_mean():
    data = {"duration": 5, "segment": SEG, "push": [{**_push(1.0, 0.3), "knwon": True}]}
    with pytest.raises(ScenarioError, match="did you mean 'known'"):
        scenario_from_dict(data)


def test_a_known_push_survives_the_toml_round_trip(tmp_path):
    from centauro_gait.scenario import scenario_toml

    data = {"duration": 5, "segment": SEG, "push": [{**_push(1.0, 0.3), "known": True}]}
    sc = scenario_from_dict(data, name="k")
    back = load_scenario(_write(tmp_path, scenario_toml(sc), "k.toml"))
    assert back.pushes == sc.pushes

"""Scenario commands with a yaw rate, and paths of waypoints (parsing and refusals)."""

import pytest

from centauro_gait.exceptions import ScenarioError
from centauro_gait.scenario import load_scenario, scenario_from_dict


def test_two_and_three_vector_commands(tmp_path):
    path = tmp_path / "turn.toml"
    path.write_text(
        "duration = 10.0\n[[segment]]\nstart = 0.0\nv = [0.1, 0.0]\n"
        "[[segment]]\nstart = 2.0\nv = [0.05, 0.0, -0.2]\n"
    )
    s = load_scenario(path)
    assert s.command(1.0).tolist() == [0.1, 0.0, 0.0]
    assert s.command(5.0).tolist() == [0.05, 0.0, -0.2]
    assert s.v_ref(5.0).tolist() == [0.05, 0.0] and s.turns
    assert not load_scenario("report").turns


def test_path_scenario():
    s = scenario_from_dict(
        {
            "duration": 60.0,
            "waypoint": [{"x": 2.0, "y": 0.0}, {"x": 2.0, "y": 2.0, "yaw": 1.5}],
            "follower": {"speed": 0.08, "wz_max": 0.1},
        }
    )
    assert [(w.x, w.y, w.yaw) for w in s.waypoints] == [(2.0, 0.0, None), (2.0, 2.0, 1.5)]
    assert s.follower.speed == 0.08 and s.follower.wz_max == 0.1 and s.turns


@pytest.mark.parametrize(
    "data, text",
    [
        ({"segment": [{"start": 0, "v": [0.1, 0, 0.1, 1]}]}, "[vx, vy, wz]"),
        ({"segment": [{"start": 0, "v": [0.1, 0, "fast"]}]}, "segment[0].v[2]"),
        ({"waypoint": [{"x": 1.0}]}, "waypoint[0] needs 'y'"),
        ({"waypoint": [{"x": 1.0, "y": 0, "yew": 1}]}, "did you mean 'yaw'"),
        ({"waypoint": [{"x": 1.0, "y": 0}], "follower": {"sped": 1}}, "did you mean 'speed'"),
        ({"waypoint": [{"x": 1.0, "y": 0}], "follower": {"speed": 0}}, "[follower] speed"),
        ({"segment": [{"start": 0, "v": [0, 0]}], "follower": {"speed": 0.1}}, "[follower] needs"),
        (
            {"segment": [{"start": 0, "v": [0, 0]}], "waypoint": [{"x": 1, "y": 0}]},
            "not both",
        ),
        ({"waypoint": [{"x": float("nan"), "y": 0}]}, "waypoint[0].x"),
    ],
)
def test_refused(data, text):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict({"duration": 10.0, **data})
    assert text in str(exc.value)

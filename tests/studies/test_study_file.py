"""Study files: expansion, seeded draws, refusals (one line, exit 2), the push search rule and
the table format; no walk is run here except where said."""

from __future__ import annotations

import math

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from centauro_gait.exceptions import RunFileError, ScenarioError
from centauro_gait.studies.__main__ import main
from centauro_gait.studies.study import PushSearch, study_from_text
from centauro_gait.studies.table import FORMAT_VERSION, read_rows, write_table
from centauro_gait.studies.tasks import bracket, case_spec, round_forces

BASE = """
[scenario]
duration = 4.0
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 1.0
v = [0.1, 0.0]
"""


def test_smoke_expands_to_grid_times_draws(smoke):
    assert len(smoke.cases) == 2 * 2 * 4 <= 20
    planners = [c.planner for c in smoke.cases]
    assert planners.count("joint") == planners.count("fixed") == 8
    # the same 4 draws at every grid point
    draws = {tuple(c.scenario["segment"][-1]["v"]) for c in smoke.cases}
    assert len(draws) == 4
    for c in smoke.cases:
        assert c.scenario["params"]["alpha"] == c.values["params.alpha"]
        (push,) = c.scenario["push"]
        assert math.hypot(*push["force"]) == pytest.approx(c.values["push.magnitude"])
        assert push["start"] == 2.0 and push["duration"] == 0.3
    assert len({case_spec(c).key for c in smoke.cases}) == 16


def test_draws_follow_the_seed():
    text = BASE + "[random]\nn = 3\nvx = {uniform = [0.0, 0.1]}\n[study]\nseed = %d\n"
    a, b, c = (study_from_text(text % s) for s in (1, 1, 2))
    va = [x.values["vx"] for x in a.cases]
    assert va == [x.values["vx"] for x in b.cases]
    assert va != [x.values["vx"] for x in c.cases]
    assert all(0.0 <= v <= 0.1 for v in va)


def test_grid_values_of_every_factor_kind():
    text = BASE + (
        '[grid]\n"params.support" = ["hybrid", "point"]\nv = [[0.05, 0.0], [0.0, 0.05]]\n'
        "duration = [3.0]\n"
    )
    s = study_from_text(text)
    assert len(s.cases) == 4
    assert {c.scenario["params"]["support"] for c in s.cases} == {"hybrid", "point"}
    assert {tuple(c.scenario["segment"][-1]["v"]) for c in s.cases} == {(0.05, 0.0), (0.0, 0.05)}
    assert all(c.scenario["duration"] == 3.0 and "push" not in c.scenario for c in s.cases)


BAD = [
    ("toml", BASE + "[grid\n", ["not valid TOML", "line"]),
    ("top-typo", BASE + "[gird]\nplanner = ['joint']\n", ["'gird'", "did you mean 'grid'"]),
    ("study-typo", BASE + '[study]\nknd = "walks"\n', ["'knd'", "did you mean 'kind'"]),
    ("kind", BASE + '[study]\nkind = "walk"\n', ["kind must be one of", "'walks'"]),
    ("no-base", '[grid]\nplanner = ["joint"]\n', ["needs a base scenario"]),
    ("builtin", '[study]\nscenario = "reprot"\n', ["scenario must be one of", "'report'"]),
    ("factor", BASE + '[grid]\n"params.alpah" = [0.5]\n', ["did you mean 'params.alpha'"]),
    ("value", BASE + '[grid]\n"params.alpha" = [0.5, 1.5]\n', ["[grid] params.alpha[1]", "alpha"]),
    ("planner", BASE + '[grid]\nplanner = ["jiont"]\n', ["planner must be one of"]),
    ("not-list", BASE + "[grid]\nvx = 0.1\n", ["[grid] vx must be a non-empty list"]),
    ("law", BASE + "[random]\nn = 2\nvx = {unifrom = [0, 1]}\n", ["did you mean 'uniform'"]),
    ("n", BASE + "[random]\nvx = {uniform = [0, 1]}\n", ["[random] n must be an integer"]),
    ("lohi", BASE + "[random]\nn = 1\nvx = {uniform = [1, 0]}\n", ["low end is above"]),
    (
        "push-incomplete",
        BASE + "[push]\nstart = 2.0\nduration = 0.3\n",
        ["needs 'force'", "'magnitude'"],
    ),
    (
        "push-late",
        BASE + "[push]\nstart = 9.0\nduration = 0.3\nforce = [0.0, 10.0]\n",
        ["case 0", "push[0].start = 9 s is not before the end"],
    ),
    (
        "push-study-factor",
        BASE + '[study]\nkind = "push"\n[grid]\n"push.magnitude" = [10.0]\n',
        ["a push study sets the push"],
    ),
    ("search-key", BASE + '[study]\nkind = "push"\n[push]\ncaps = 5\n', ["did you mean 'cap'"]),
    ("probes", BASE + '[study]\nkind = "push"\n[push]\nprobes = 0\n', ["probes must be"]),
    ("heatmap", BASE + '[figures]\nheatmap = {x = "planner"}\n', ["[figures] heatmap must be"]),
    (
        "heatmap-column",
        BASE + '[figures]\nheatmap = {x = "planer", y = "v_x"}\n',
        ["no such column (did you mean 'planner'?)"],
    ),
    ("same-walk", BASE + '[grid]\nplanner = ["joint", "joint"]\n', ["case 0 and case 1 are"]),
]


@pytest.mark.parametrize("name,text,words", BAD, ids=[b[0] for b in BAD])
def test_bad_study_is_one_line_exit_2(tmp_path, capsys, name, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet", "--workers", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"centauro-gait: error: {path}:"), err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "out" / "study.parquet").exists()


def test_option_errors_are_exit_2(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(BASE)
    code = main(["sweep", str(study), "--out", str(tmp_path), "--workers", "2",
                 "--scheduler", "tcp://127.0.0.1:1"])  # fmt: skip
    assert code == 2 and "--workers" in capsys.readouterr().err
    assert main(["sweep", str(study)]) == 2  # --out is required (argparse)
    assert "--out" in capsys.readouterr().err
    (tmp_path / "study.parquet").write_bytes(b"junk")
    assert main(["sweep", str(study), "--out", str(tmp_path), "--quiet"]) == 2
    assert "exists: --resume completes it" in capsys.readouterr().err
    assert main(["sweep", str(study), "--out", str(tmp_path), "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "study.parquet: not a readable Parquet file" in err and len(err.splitlines()) == 1


def _search(threshold: float, cfg: PushSearch) -> tuple[float, float | None, int]:
    """The k-ary search against a robot that survives exactly the forces <= threshold."""
    rows: list[dict] = []
    for r in range(cfg.rounds):
        forces = round_forces(cfg, r, rows)
        if r == 0:
            assert len(forces) == cfg.probes  # round 0 always probes
        rows += [{"push_magnitude": f, "survived": f <= threshold} for f in forces]
    assert round_forces(cfg, cfg.rounds, rows) == []  # closed after cfg.rounds rounds
    lo, hi = bracket(rows)
    return lo, hi, len(rows)


@pytest.mark.parametrize("probes", [1, 2, 3, 5])
@pytest.mark.parametrize("threshold", [0.0, 7.3, 99.99, 250.0, 399.0, 400.0, 1e4])
def test_k_ary_search_brackets_the_threshold(threshold, probes):
    cfg = PushSearch(cap=400.0, resolution=10.0, probes=probes)
    lo, hi, walks = _search(threshold, cfg)
    if threshold >= cfg.cap:
        assert (lo, hi) == (cfg.cap, None) and walks == probes  # the cap survived: one round
        return
    assert lo <= threshold < hi and hi - lo <= cfg.resolution + 0.01
    assert walks <= probes * cfg.rounds


def test_table_round_trip_and_version(tmp_path):
    rows = [
        {"key": "b", "index": 1, "survived": True, "params.T": 3},
        {"key": "a", "index": 0, "survived": False, "params.T": 2.5},
    ]
    meta = {"format_version": str(FORMAT_VERSION), "study": "x = 1", "study_sha256": "0"}
    path = write_table(tmp_path / "study.parquet", rows, meta)
    t = pq.read_table(path)  # read back with pyarrow alone
    assert t.column("key").to_pylist() == ["a", "b"]  # in the study's order
    assert t.column("params.T").type == pa.float64()
    assert t.column("params.T").to_pylist() == [2.5, 3.0]
    assert t.schema.metadata[b"study"] == b"x = 1"
    assert read_rows(path)[0][1]["survived"] is True
    write_table(path, rows, {**meta, "format_version": "0"})
    with pytest.raises(RunFileError, match="format_version 0, this version reads 1"):
        read_rows(path)


def test_study_errors_name_the_field():
    with pytest.raises(ScenarioError, match=r"\[random\] vx.uniform of .*|uniform must be"):
        study_from_text(BASE + "[random]\nn = 1\nvx = {uniform = [0]}\n")

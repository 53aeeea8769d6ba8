"""The command line: --out checks, exit codes, run directories that cannot be mixed up, the lock
between concurrent writers and SIGINT."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from centauro_gait import cli
from centauro_gait.cli import main
from centauro_gait.runs import manifest
from centauro_gait.runs.joints import write_joints
from centauro_gait.runs.trajectory import read_trajectory
from conftest import fake_joints  # noqa: E402

#: The console script of this interpreter (not a pyenv shim: SIGINT must reach Python).
EXE = str(Path(sys.executable).parent / "centauro-gait")

SHORT = """duration = {duration}
[[segment]]
start = 0.0
v = [0.05, 0.0]
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT.format(duration=1.0))
    return path


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def _walk(scenario, out, *extra) -> int:
    return main(["walk", "--scenario", str(scenario), "--out", str(out), "--quiet", *extra])


def _run(d: Path) -> dict:
    return json.loads((d / "summary.json").read_text())["run"]


# ------------------------------------------------------------------------------ help


def test_help_documents_the_exit_codes(capsys):
    for command in ([], ["walk"], ["ik"], ["simulate"]):
        with pytest.raises(SystemExit):
            main([*command, "--help"])
        out = capsys.readouterr().out
        for code, what in ((0, "done"), (2, "user mistake"), (3, "fall"), (4, "solver")):
            assert f"  {code} " in out and what in out, (command, code)
        assert "130" in out and "interrupted" in out


# ------------------------------------------------------------------------------ --out


def test_out_empty_refused_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # the scenario does not exist: --out is checked first, and nothing is written here
    assert _walk(tmp_path / "missing.toml", "") == 2
    assert "--out must name a directory" in _err_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_a_file_or_under_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert _walk(tmp_path / "missing.toml", f) == 2
    assert f"--out {f}: is a file" in _err_line(capsys)
    assert _walk(tmp_path / "missing.toml", f / "sub") == 2
    assert "cannot create the directory" in _err_line(capsys)
    assert f.read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into any directory")
def test_out_not_writable(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir(mode=0o555)
    assert _walk(tmp_path / "missing.toml", d) == 2
    assert "not writable" in _err_line(capsys)


def test_out_is_created(tmp_path, scenario, capsys):
    out = tmp_path / "a" / "b"
    assert _walk(scenario, out, "--no-plots") == 0
    assert read_trajectory(out).n_knots > 0
    assert not (out / ".lock").exists()  # released


def test_walk_beyond_the_budget_is_refused_before_walking(tmp_path, capsys, monkeypatch):
    from centauro_gait.walk import runner

    def never(*args, **kwargs):
        raise AssertionError("walked")

    monkeypatch.setattr(runner, "_run_scenario", never)  # the closed loop itself
    path = tmp_path / "long.toml"
    path.write_text(SHORT.format(duration=1e6))
    assert _walk(path, tmp_path / "run") == 2
    line = _err_line(capsys)
    assert "--force" in line or "force" in line, line
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == []
    with pytest.raises(AssertionError, match="walked"):  # forced: it would walk
        _walk(path, tmp_path / "run", "--force")


# ------------------------------------------------------------------------------ stale files


def test_rewalk_sets_the_previous_run_aside_and_simulate_refuses_its_joints(
    tmp_path, scenario, capsys
):
    out = tmp_path / "run"
    assert _walk(scenario, out) == 0
    first = _run(out)
    write_joints(out, fake_joints(first["id"]), csv=True)  # as 'ik --csv' writes them
    manifest.add_files(out, first["id"], ["joints.npz", "joints.csv"])
    for name in ("sim.npz", "sim.gif", "walk.gif"):
        (out / name).write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()

    assert _walk(scenario, out) == 0
    line = _err_line(capsys)
    for name in ("joints.npz", "joints.csv", "sim.npz", "sim.gif", "walk.gif", "plane.png"):
        assert name in line
        assert not (out / name).exists() or name == "plane.png"  # plots: written again
        assert (out / ".previous" / name).is_file()
    assert (out / "notes.txt").read_text() == "mine"  # not the library's: left alone
    second = _run(out)
    assert second["id"] != first["id"]
    assert set(second["files"]) == {"trajectory.npz", "plane.png", "velocity.png"}

    # the old joints put back: refused before MuJoCo, naming the file and why
    (out / "joints.npz").write_bytes((out / ".previous" / "joints.npz").read_bytes())
    assert main(["simulate", str(out), "--quiet", "--no-plots"]) == 2
    line = _err_line(capsys)
    assert "joints.npz" in line and f"derived from run {first['id']}" in line


def test_ik_refuses_a_summary_whose_hashes_do_not_match(tmp_path, scenario, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert _walk(scenario, a, "--no-plots") == 0
    scenario.write_text(SHORT.format(duration=1.2))
    assert _walk(scenario, b, "--no-plots") == 0
    # the trajectory of another walk beside a's summary (the mixed-up directory)
    (a / "trajectory.npz").write_bytes((b / "trajectory.npz").read_bytes())
    assert main(["ik", str(a), "--quiet", "--no-plots"]) == 2
    line = _err_line(capsys)
    assert "trajectory.npz" in line and "sha256 differs" in line
    # a summary of an older version (no manifest)
    data = json.loads((b / "summary.json").read_text())
    del data["run"]
    (b / "summary.json").write_text(json.dumps(data))
    assert main(["ik", str(b), "--quiet", "--no-plots"]) == 2
    assert "summary.json" in (line := _err_line(capsys)) and "no run manifest" in line


def test_simulate_refuses_joints_changed_since_written(tmp_path, scenario, capsys):
    out = tmp_path / "run"
    assert _walk(scenario, out, "--no-plots") == 0
    run = _run(out)
    write_joints(out, fake_joints(run["id"]))
    manifest.add_files(out, run["id"], ["joints.npz"])
    write_joints(out, fake_joints(run["id"], n=5))  # same run id, other content
    assert main(["simulate", str(out), "--quiet", "--no-plots"]) == 2
    line = _err_line(capsys)
    assert "joints.npz" in line and "sha256 differs" in line


@pytest.mark.scenario
def test_walk_ik_simulate_are_one_run(tmp_path, scenario, capsys):
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    out = tmp_path / "run"
    assert _walk(scenario, out, "--ik") == 0
    assert main(["simulate", str(out), "--quiet", "--duration", "0.3"]) == 0
    run = _run(out)
    listed = {n for n in manifest.LIBRARY_FILES if (out / n).is_file()} - {"summary.json"}
    assert set(run["files"]) == listed  # every file written is in the manifest
    manifest.check_files(out, sorted(listed))  # with the hash of its bytes
    with np.load(out / "joints.npz") as j, np.load(out / "sim.npz") as s:
        assert str(j["run_id"]) == str(s["run_id"]) == run["id"]
    assert json.loads((out / "sim_summary.json").read_text())["run_id"] == run["id"]
    capsys.readouterr()
    assert main(["ik", str(out), "--quiet", "--no-plots"]) == 0  # again: sim files set aside
    line = _err_line(capsys)
    assert "sim.npz" in line and "joints.npz" in line
    assert not (out / "sim.npz").exists() and "sim.npz" not in _run(out)["files"]


# ------------------------------------------------------------------------------ exit codes


def test_a_fall_exits_3_with_the_partial_walk(tmp_path, capsys):
    path = tmp_path / "push.toml"
    push = "[[push]]\nstart = 0.5\nduration = 0.3\nforce = [0.0, 1500.0]\n"
    path.write_text(SHORT.format(duration=2.0) + push)
    out = tmp_path / "run"
    assert _walk(path, out, "--no-plots") == 3
    assert "would fall" in _err_line(capsys)
    summ = json.loads((out / "summary.json").read_text())
    traj = read_trajectory(out)
    assert summ["fall"]["kind"] == "fall" and 0.5 <= summ["fall"]["t"] < 2.0
    assert traj.t[-1] <= summ["fall"]["t"]  # nothing after the fall
    manifest.check_files(out, ["trajectory.npz"])  # the partial walk is a run of its own


@pytest.mark.parametrize("kind, code", [("solver", 4), ("fall", 3), (None, 3)])
def test_fall_kind_gives_the_exit_code(tmp_path, scenario, capsys, monkeypatch, kind, code):
    from centauro_gait.walk import runner

    real = runner.run_scenario

    def stopped(*args, **kwargs):
        traj = real(*args, **kwargs)
        fall = {"t": float(traj.t[-1]), "reason": "test stop"}
        if kind is not None:
            fall["kind"] = kind
        return dataclasses.replace(traj, fall=fall)

    monkeypatch.setattr(runner, "run_scenario", stopped)
    out = tmp_path / "run"
    assert _walk(scenario, out, "--no-plots") == code
    assert "test stop" in _err_line(capsys)
    assert json.loads((out / "summary.json").read_text())["fall"]["reason"] == "test stop"
    manifest.check_files(out, ["trajectory.npz"])  # written, in the run's manifest


def test_infeasible_qp_exits_4(tmp_path, scenario, capsys, monkeypatch):
    from centauro_gait.exceptions import InfeasibleQPError, QPDiagnostics
    from centauro_gait.walk import runner

    def failing(*args, **kwargs):
        raise InfeasibleQPError("QP failed", QPDiagnostics(solver="daqp", status="infeasible"))

    monkeypatch.setattr(runner, "run_scenario", failing)
    assert _walk(scenario, tmp_path / "run", "--no-plots") == 4
    assert "solver failure" in _err_line(capsys)
    assert not (tmp_path / "run" / ".lock").exists()


# ------------------------------------------------------------------------------ concurrency


def _sigint_default() -> None:
    """In the child before exec: SIGINT's default disposition. A suite started as a background
    job of a non-interactive shell inherits SIGINT ignored, and so would the command (which
    then, rightly, keeps ignoring it): the SIGINT tests would see it walk to the end."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(scenario, out) -> subprocess.Popen:
    cmd = [EXE, "walk", "--scenario", str(scenario), "--out", str(out), "--quiet", "--no-plots"]
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen(
        cmd, stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_sigint_default
    )


def test_second_concurrent_writer_refuses(tmp_path, scenario):
    scen = tmp_path / "long.toml"
    scen.write_text(SHORT.format(duration=60.0))  # still walking when the second starts
    out = tmp_path / "run"
    first = _start(scen, out)
    deadline = time.monotonic() + 60
    while not (out / ".lock").exists():  # the first writer holds the directory
        assert first.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    second = _start(scen, out)
    _, err2 = second.communicate(timeout=120)
    assert first.poll() is None  # the first still walks: the refusal is not a sequence
    assert second.returncode == 2
    lines = err2.strip().splitlines()
    assert len(lines) == 1 and ".lock" in lines[0] and f"pid {first.pid}" in lines[0]
    first.send_signal(signal.SIGINT)
    _, err1 = first.communicate(timeout=120)
    assert first.returncode == 130, err1
    assert sorted(p.name for p in out.iterdir()) == []  # nothing written, lock released
    assert main(["walk", "--scenario", str(scenario), "--out", str(out), "--quiet"]) == 0
    manifest.check_files(out, ["trajectory.npz", "plane.png", "velocity.png"])


@pytest.mark.scenario
def test_simultaneous_writers_never_mix_files(tmp_path):
    """The issue's case (two walks started together, 1 of 5 tries mixed): 5 tries."""
    scen = tmp_path / "w.toml"
    scen.write_text(SHORT.format(duration=2.0))
    for i in range(5):
        out = tmp_path / f"run{i}"
        procs = [_start(scen, out), _start(scen, out)]
        codes = [p.wait(timeout=120) for p in procs]
        assert sorted(codes) in ([0, 0], [0, 2]), codes  # [0, 0] only if one ended first
        manifest.check_files(out, ["trajectory.npz"])


# ------------------------------------------------------------------------------ SIGINT


def _interrupt(args, when) -> tuple[int, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.Popen(
        [EXE, *args], stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_sigint_default
    )
    when(p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


def _numpy_loaded(p: subprocess.Popen) -> None:
    """Wait until the process loads numpy: the package's start-up imports, past Python's own."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and p.poll() is None:
        try:
            if "_multiarray_umath" in Path(f"/proc/{p.pid}/maps").read_text():
                return
        except OSError:
            pass
        time.sleep(0.002)


@pytest.mark.skipif(
    importlib.util.find_spec("centauro_gait._startup") is None or not Path("/proc").is_dir(),
    reason="needs the start-up guard imported first by centauro_gait/__init__.py (and Linux)",
)
def test_sigint_during_start_up_is_one_line(tmp_path):
    args = ["walk", "--scenario", "report", "--out", str(tmp_path / "run"), "--quiet"]
    for delay in (0.0, 0.1, 0.3):
        code, err = _interrupt(args, lambda p, d=delay: (_numpy_loaded(p), time.sleep(d)))
        assert code == 130 and "Traceback" not in err, (delay, err)
        assert err.strip().splitlines() == ["centauro-gait: interrupted"]


def test_sigint_while_walking_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    args = ["walk", "--scenario", "report", "--out", str(out), "--quiet", "--no-plots"]

    def walking(p):
        deadline = time.monotonic() + 60
        while not (out / ".lock").exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)

    code, err = _interrupt(args, walking)
    assert code == 130 and "Traceback" not in err, err
    assert err.strip().splitlines() == ["centauro-gait: interrupted"]
    assert sorted(p.name for p in out.iterdir()) == []  # no file, the lock released


def test_an_interrupt_turned_into_another_error_is_still_an_interrupt(monkeypatch, capsys):
    """A KeyboardInterrupt raised inside a library can come out as another exception (seen
    once: a TypeError out of np.unique, a traceback and exit 1): after SIGINT it is reported
    as the interrupt (one line, 130); without SIGINT the error is not hidden."""

    def boom(argv):
        raise TypeError("what np.unique gave once")

    monkeypatch.setattr(cli, "_main", boom)
    monkeypatch.setattr(cli, "_interrupted", False)
    with pytest.raises(KeyboardInterrupt):
        cli._on_sigint(signal.SIGINT, None)
    assert cli._interrupted
    assert cli.main(["walk"]) == 130
    assert capsys.readouterr().err.strip().splitlines() == ["centauro-gait: interrupted"]
    monkeypatch.setattr(cli, "_interrupted", False)
    with pytest.raises(TypeError):
        cli.main(["walk"])


def test_cli_imports_little():
    """The start-up of the command line imports no planner before ``main`` runs."""
    assert "PLANNERS" not in vars(cli) and "DEFAULT_SOLVER" not in vars(cli)


# ------------------------------------------------------------------------------ polish


def test_version(capsys):
    from centauro_gait import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"centauro-gait {__version__}"


def _help(capsys, *command) -> str:
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    return capsys.readouterr().out


def test_help_lists_choices_and_has_no_rest(capsys):
    from centauro_gait.planning.solve.backends import available_solvers

    top = _help(capsys)
    for rest in ("``", ":func:", ":mod:", ":class:"):
        assert rest not in top
    walk = " ".join(_help(capsys, "walk").split())  # argparse wraps the help text
    for name in available_solvers():
        assert name in walk.split("--solver SOLVER QP solver", 1)[1].split("--planner")[0]
    for command in (["walk"], ["ik"], ["simulate"]):
        text = " ".join(_help(capsys, *command).split())
        assert "--quiet print only errors" in text, command
    parser = cli.build_parser()
    for action in parser._subparsers._group_actions[0].choices["walk"]._actions:
        if action.choices is not None:  # every choice is in the help
            shown = " ".join(_help(capsys, "walk").split())
            assert all(str(c) in shown for c in action.choices), action.dest


def test_scenarios_table_lists_builtins_and_examples(capsys):
    from centauro_gait.scenario import BUILTIN

    assert main(["scenarios"]) == 0
    rows = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()]
    # the checkout's examples (found installed in place or not: pytest runs from the root)
    root = Path(__file__).resolve().parents[1]
    examples = sorted(p.stem for p in (root / "examples" / "scenarios").glob("*.toml"))
    assert examples and set(BUILTIN) | set(examples) <= set(rows)


def test_scenarios_toml_loads_back_to_the_same_scenario(tmp_path, capsys):
    from centauro_gait.scenario import Waypoint, load_scenario

    names = list(cli._out._catalogue())
    for name in names:
        assert main(["scenarios", "--toml", name]) == 0
        path = tmp_path / f"{name}.toml"
        path.write_text(capsys.readouterr().out)
        assert load_scenario(path) == load_scenario(cli._out._catalogue()[name]), name
    # also a path with a turn, waypoints with the follower and pushes (a file given by path)
    src = tmp_path / "src.toml"
    src.write_text(
        'name = "path"\nduration = 9.5\n[params]\nzmp_margin = 0.02\n'
        "[[waypoint]]\nx = 1.0\ny = 0.5\nyaw = 1.2\n[[waypoint]]\nx = 2.0\ny = 0.25\n"
        "[follower]\nspeed = 0.08\n[[push]]\nstart = 2.0\nduration = 0.25\nforce = [10.0, -5.5]\n"
    )
    assert main(["scenarios", "--toml", str(src)]) == 0
    back = tmp_path / "back.toml"
    back.write_text(capsys.readouterr().out)
    sc = load_scenario(back)
    assert sc == load_scenario(src) and sc.waypoints[0] == Waypoint(1.0, 0.5, 1.2)
    src.write_text(SHORT.format(duration=4.0) + "[[segment]]\nstart = 1.0\nv = [0.05, 0.0, 0.1]\n")
    assert main(["scenarios", "--toml", str(src)]) == 0
    back.write_text(capsys.readouterr().out)
    assert load_scenario(back) == load_scenario(src) and load_scenario(back).segments[1].wz == 0.1


def test_walk_writes_a_verdict(tmp_path, scenario, capsys):
    out = tmp_path / "run"
    assert main(["walk", "--scenario", str(scenario), "--out", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr().out
    v = json.loads((out / "summary.json").read_text())["verdict"]
    assert set(v["checks"]) == {"fall", "zmp_margin"}
    margin = json.loads((out / "summary.json").read_text())["figures"][
        "min_zmp_margin_point_polygon"
    ]
    assert v["checks"]["zmp_margin"]["value"] == margin
    assert v["status"] == ("pass" if margin >= v["thresholds"]["zmp_margin"] else "warn")
    assert f"verdict: {v['status'].upper()}" in printed


def test_a_fallen_walk_is_never_pass(tmp_path, capsys):
    path = tmp_path / "push.toml"
    push = "[[push]]\nstart = 0.5\nduration = 0.3\nforce = [0.0, 1500.0]\n"
    path.write_text(SHORT.format(duration=2.0) + push)
    out = tmp_path / "run"
    assert main(["walk", "--scenario", str(path), "--out", str(out), "--no-plots"]) == 3
    v = json.loads((out / "summary.json").read_text())["verdict"]
    assert v["status"] == "fail" and v["checks"]["fall"]["status"] == "fail"
    assert "verdict: FAIL" in capsys.readouterr().out


def test_verdict_of_a_simulation_against_the_thresholds():
    from centauro_gait.runs.verdict import Thresholds, verdict

    th = Thresholds()
    walk = {"fall": None, "figures": {"min_zmp_margin_point_polygon": 0.01}}
    good = {
        "falls": False,
        "slip_max": 0.5 * th.slip,
        "com_err_max": 0.001,
        "tilt_error_max_deg": 1.0,
    }
    assert verdict(walk, good)["status"] == "pass"
    for key, bad in (
        ("slip_max", 2 * th.slip),
        ("com_err_max", 0.101),
        ("tilt_error_max_deg", 6.9),
    ):
        assert verdict(walk, {**good, key: bad})["status"] == "warn", key
    fell = {**good, "falls": True, "fall": {"t": 3.0, "reason": "tilt"}}
    assert verdict(walk, fell)["status"] == "fail"
    assert verdict({**walk, "figures": {}}, good)["checks"]["zmp_margin"]["status"] == "warn"


def test_joints_csv_only_on_request(tmp_path, capsys):
    pytest.importorskip("pinocchio")
    from centauro_gait.runs.joints import CSV_NAME

    path = tmp_path / "walk.toml"
    path.write_text(SHORT.format(duration=1.5))
    out = tmp_path / "run"
    assert _walk(path, out, "--ik", "--no-plots") == 0
    assert (out / "joints.npz").is_file() and not (out / CSV_NAME).exists()
    assert main(["ik", str(out), "--quiet", "--no-plots", "--csv"]) == 0
    assert (out / CSV_NAME).is_file() and CSV_NAME in _run(out)["files"]
    header = (out / CSV_NAME).read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "base_x"]


def test_a_bad_scenario_creates_no_out_directory(tmp_path, capsys):
    """The scenario is read before ``--out`` is created: a mistake leaves nothing behind."""
    out = tmp_path / "new" / "run"
    assert _walk(tmp_path / "missing.toml", out) == 2
    assert "missing.toml" in _err_line(capsys)
    assert not (tmp_path / "new").exists()

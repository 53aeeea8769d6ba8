"""The bad-input catalogue: every bad input, bad file and misuse of the CLI, and what it must get.

Each case is a ``centauro-gait`` invocation (a scenario TOML given to ``walk``, or other
arguments, or a run directory with a broken file given to ``ik``/``simulate``) with its
documented exit code (2 user mistake, 3 fall, 4 solver failure, 130 interrupted). A case passes
when the exit code is the documented one, stderr holds exactly one line (for a non-zero exit)
containing the case's key words, and no "Traceback" is printed. A few cases are valid edge
inputs that must walk (exit 0). ``needs`` names the work a case depends on (so a failing case
is attributed): ``budget`` (CLI calls walk.budget.check_budget), ``force`` (``--force``),
``out`` (``--out`` checked before work), ``run-dir`` (manifest, stale files), ``lock``
(concurrent writers), ``exit-codes`` (3/4), ``interrupt``, ``cli-parser`` (argparse errors on
one line).

    python benchmarks/bad_inputs.py [--json docs/data/bad_inputs.json] [--jobs 2] [-k WORD]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

CLI = [sys.executable, "-m", "centauro_gait.cli"]
SEG = "[[segment]]\nstart = 0.0\nv = [0.1, 0.0]\n"
BASE = "duration = 2.0\n" + SEG


@dataclass
class Case:
    """One catalogue entry.

    Attributes:
        id: Short unique name.
        what: The bad input, in words.
        group: scenario, params, cli, run-file, budget, exit-code, concurrency, interrupt.
        expect: Documented exit code.
        needle: Words stderr must contain (case-insensitive; all of them).
        toml: Scenario file content (str or bytes) written to TOML; None: none.
        args: CLI arguments; placeholders {toml}, {out} (fresh, absent), {run} (a copy of a
            finished walk, mutated by ``mutate``), {tmp}.
        mutate: (file, content) applied to {run}: bytes written, None deleted, "pickle" an
            object array, "half" the file truncated to half, "other" the file of another run.
        needs: The work this case depends on (None: in place).
    """

    id: str
    what: str
    group: str
    expect: int = 2
    needle: tuple[str, ...] = ()
    toml: str | bytes | None = None
    args: tuple[str, ...] = ("walk", "--scenario", "{toml}", "--out", "{out}", "--quiet")
    mutate: tuple[str, object] | None = None
    needs: str | None = None
    special: str | None = None
    result: dict = field(default_factory=dict)


def _scen(what, text, needle, id_, needs=None, expect=2):
    return Case(id_, what, "scenario", expect, needle, text, needs=needs)


SCENARIO_CASES = [
    _scen("not valid TOML", "duration = = 5\n", ("not valid TOML",), "toml-syntax"),
    _scen("not UTF-8", b"duration = 5.0\n# caf\xe9\n" + SEG.encode(), ("UTF-8",), "latin1"),
    _scen("empty file", "", ("duration",), "empty"),
    _scen("missing duration", SEG, ("duration",), "no-duration"),
    _scen("duration = 0", "duration = 0\n" + SEG, ("duration", "> 0"), "duration-0"),
    _scen("negative duration", "duration = -1\n" + SEG, ("duration", "> 0"), "duration-neg"),
    _scen("duration a string", 'duration = "5"\n' + SEG, ("duration", "number"), "duration-str"),
    _scen("duration nan", "duration = nan\n" + SEG, ("duration", "finite"), "duration-nan"),
    _scen("duration inf", "duration = inf\n" + SEG, ("duration", "finite"), "duration-inf"),
    _scen("duration a boolean", "duration = true\n" + SEG, ("duration",), "duration-bool"),
    _scen("duration < dt", "duration = 0.01\n" + SEG, ("shorter than", "dt"), "short"),
    _scen(
        "duration < [params] dt",
        "duration = 0.05\n[params]\ndt = 0.1\nM = 10\n" + SEG,
        ("[params] dt",),
        "short-params-dt",
    ),
    _scen("misspelt top-level key", "duraton = 3\n" + BASE, ("did you mean 'duration'",), "typo"),
    _scen("unknown top-level key", "xyzzy = 1\n" + BASE, ("'xyzzy'", "allowed"), "unknown-key"),
    _scen("name not a string", "name = 5\n" + BASE, ("'name'",), "name-int"),
    _scen("push = 5", "push = 5\n" + BASE, ("'push'", "[[push]]"), "push-int"),
    _scen("[push] as one table", BASE + "[push]\nstart = 1.0\n", ("'push'",), "push-table"),
    _scen("push = [5]", "push = [5]\n" + BASE, ("push[0]", "table"), "push-list-int"),
    _scen("segment = 5", "duration = 2.0\nsegment = 5\n", ("'segment'",), "segment-int"),
    _scen("segment = []", "duration = 2.0\nsegment = []\n", ("[[segment]]",), "segment-empty"),
    _scen("no segment", "duration = 2.0\n", ("[[segment]]",), "no-segment"),
    _scen("params = [1]", "params = [1]\n" + BASE, ("'params'",), "params-list"),
]


def _push(body: str, what: str, needle, id_: str) -> Case:
    return _scen(what, BASE + "[[push]]\n" + body, needle, id_)


PUSH_CASES = [
    _push("start = 1.0\nforce = [0, 1]\n", "push without duration", ("duration",), "push-no-dur"),
    _push("duration = 0.3\nforce = [0, 1]\n", "push without start", ("start",), "push-no-start"),
    _push("start = 1.0\nduration = 0.3\n", "push without force", ("force",), "push-no-force"),
    _push("start = 1.0\nduration = 0.3\nforce = 3\n", "force a number", ("push[0].force",), "f-n"),
    _push(
        "start = 1.0\nduration = 0.3\nforce = [1, 2, 3]\n",
        "force of three",
        ("push[0].force",),
        "f-3",
    ),
    _push(
        'start = 1.0\nduration = 0.3\nforce = ["a", 1]\n',
        "force not numbers",
        ("push[0].force[0]",),
        "f-str",
    ),
    _push(
        "start = 1.0\nduration = 0.0\nforce = [0, 1]\n",
        "push of zero duration",
        ("push[0].duration", "> 0"),
        "push-zero",
    ),
    _push(
        "start = 1.0\nduration = -0.3\nforce = [0, 1]\n",
        "push of negative duration",
        ("push[0].duration", "> 0"),
        "push-neg",
    ),
    _push(
        "start = -1.0\nduration = 0.3\nforce = [0, 1]\n",
        "push before the start",
        ("push[0].start", ">= 0"),
        "push-start-neg",
    ),
    _push(
        "start = 2.0\nduration = 0.3\nforce = [0, 1]\n",
        "push at the end",
        ("push[0].start", "duration = 2 s"),
        "push-at-end",
    ),
    _push(
        "start = 5.0\nduration = 0.3\nforce = [0, 1]\n",
        "push after the end",
        ("push[0].start", "duration = 2 s"),
        "push-after-end",
    ),
    _push(
        "start = 1.0\nduration = 0.3\nforse = [0, 1]\n",
        "misspelt push key",
        ("did you mean 'force'",),
        "push-typo",
    ),
    _push(
        "start = 1.0\nduration = 0.3\nforce = [0, 1]\nside = 1\n",
        "extra push key",
        ("'side'",),
        "push-extra",
    ),
    _push(
        "start = 1.0\nduration = 0.3\nforce = [0, nan]\n",
        "force nan",
        ("push[0].force[1]", "finite"),
        "f-nan",
    ),
]


def _seg(segs: str, what: str, needle, id_: str, duration: float = 2.0) -> Case:
    return _scen(what, f"duration = {duration}\n" + segs, needle, id_)


def _s(start, v="[0.1, 0.0]", extra=""):
    return f"[[segment]]\nstart = {start}\nv = {v}\n{extra}"


SEGMENT_CASES = [
    _seg(_s(1.0), "first segment not at 0", ("segment[0].start", "0.0"), "seg0"),
    _seg(_s(0.0, "[0.1]"), "v of one number", ("segment[0].v",), "v-1"),
    _seg(_s(0.0, '"fast"'), "v a string", ("segment[0].v",), "v-str"),
    _seg(_s(0.0, "[nan, 0]"), "v nan", ("segment[0].v[0]", "finite"), "v-nan"),
    _seg("[[segment]]\nstart = 0.0\n", "segment without v", ("segment[0]", "'v'"), "no-v"),
    _seg(_s(0.0) + _s(0.0), "two segments at one time", ("segment[1].start",), "seg-equal"),
    _seg(_s(0.0) + _s(1.5) + _s(1.0), "segments not increasing", ("segment[2]",), "seg-dec"),
    _seg(_s(0.0) + _s(2.0), "segment at the end", ("segment[1]", "duration = 2 s"), "seg-end"),
    _seg(_s(0.0) + _s(9.0), "segment after the end", ("segment[1]", "duration"), "seg-after"),
    _seg(_s(0.0, extra="strat = 1\n"), "misspelt segment key", ("did you mean",), "seg-typo"),
    _seg(_s(-1.0), "negative segment start", ("segment[0].start",), "seg-neg"),
]


def _par(line: str, needle, id_: str, what: str | None = None, needs=None) -> Case:
    text = "duration = 2.0\n[params]\n" + line + "\n" + SEG
    return Case(id_, what or f"[params] {line}", "params", 2, needle, text, needs=needs)


PARAM_CASES = [
    _par("M = 20.5", ("M must be an integer",), "M-frac"),
    _par('M = "20"', ("M must be a number",), "M-str"),
    _par("M = 0", ("M must be an integer >= 1",), "M-0"),
    _par("M = -5", ("M",), "M-neg"),
    _par("M = true", ("M must be a number",), "M-bool"),
    _par("M = 5", ("horizon",), "M-short"),
    _par("M_P = 0", ("M_P",), "MP-0"),
    _par("M_P = 2.5", ("M_P must be an integer",), "MP-frac"),
    _par("M = 80", ("M_P must be >= 3",), "MP-small"),
    _par("gait_commit_slots = -1", ("gait_commit_slots",), "commit-neg"),
    _par("gait_commit_slots = 1.5", ("gait_commit_slots",), "commit-frac"),
    _par("dt = 0", ("dt must be > 0",), "dt-0"),
    _par("dt = -0.05", ("dt must be > 0",), "dt-neg"),
    _par("dt = 1.0\nM = 30\nM_P = 30", ("dt must be <= T/4",), "dt-big"),
    _par("T = 0", ("T must be > 0",), "T-0"),
    _par("T = -3", ("T must be > 0",), "T-neg"),
    _par("beta = 0.7", ("beta must be in [0.75, 1)",), "beta-low"),
    _par("beta = 1.0", ("beta",), "beta-1"),
    _par('beta = "0.8"', ("beta must be a number",), "beta-str"),
    _par("beta = 0.99", ("swing",), "swing-short"),
    _par("alpha = 0", ("alpha",), "alpha-0"),
    _par("alpha = 1.2", ("alpha",), "alpha-big"),
    _par('partition = "diagonal"', ("partition must be one of",), "partition"),
    _par("partition = 5", ("partition must be one of",), "partition-int"),
    _par('partition = "adaptive"\nalpha = 0.4', ("alpha = 0.5",), "adaptive-alpha"),
    _par('adaptive_rule = "votes"', ("adaptive_rule",), "adaptive-rule"),
    _par("adaptive_ratio = 0.5", ("adaptive_ratio must be >= 1",), "adaptive-ratio"),
    _par('designation = "x"', ("designation must be one of",), "designation"),
    _par("designation_inset = 0.7", ("designation_inset",), "inset"),
    _par('support = "square"', ("support must be one of",), "support"),
    _par('recovery = "maybe"', ("recovery must be one of",), "recovery"),
    _par("zmp_margin = -0.01", ("zmp_margin",), "margin-neg"),
    _par("zmp_margin = 0.5", ("zmp_margin",), "margin-big"),
    _par("delta_p = [0.05]", ("delta_p must be a pair",), "dp-1"),
    _par("delta_p = [0, 0.05]", ("delta_p",), "dp-0"),
    _par('delta_p = "big"', ("delta_p",), "dp-str"),
    _par("delta_p = [[0.05, 0.05]]", ("delta_p must be a pair",), "dp-nested"),
    _par("footspan_lr_max = [0.3, 0.4]", ("exclude the nominal stance",), "footspan"),
    _par("footspan_fb_min = [1.3, -0.2]", ("footspan_fb_min must be <=",), "footspan-order"),
    _par("w_footstep = -1", ("w_footstep must be >= 0",), "w-neg"),
    _par("w_jerk = 0\nw_aux_jerk = 0", ("w_jerk or w_aux_jerk",), "w-reg"),
    _par("h = 0", ("h must be > 0",), "h-0"),
    _par("h = nan", ("h must be finite",), "h-nan"),
    _par("h = inf", ("h must be finite",), "h-inf"),
    _par("g = 0", ("g must be > 0",), "g-0"),
    _par("mass = -1", ("mass must be > 0",), "mass"),
    _par("stance_length = 0", ("stance_length",), "stance"),
    _par("v_max = [0, 0.1]", ("v_max",), "vmax"),
    _par("w_vel = [-1, 0]", ("w_vel",), "wvel"),
    _par("footstep_lead = 1", ("footstep_lead must be true or false",), "flag-int"),
    _par('zmp_between_knots = "yes"', ("zmp_between_knots",), "flag-str"),
    _par("v_min_step = -1", ("v_min_step",), "vmin"),
    _par("w_slack = -1", ("w_slack",), "w-slack"),
    _par("zmp_margni = 0.01", ("did you mean 'zmp_margin'",), "param-typo"),
    _par("omega = 3", ("'omega'", "allowed"), "param-unknown"),
    _par("M = 1000\nM_P = 34", ("M = 1000", "memory"), "budget-M", needs="budget"),
]
for c in PARAM_CASES[-1:]:
    c.group = "budget"

BUDGET_CASES = [
    _scen(
        "duration = 1e6", "duration = 1e6\n" + SEG, ("duration", "force"), "budget-dur", "budget"
    ),
    _scen("duration = 1e300", "duration = 1e300\n" + SEG, ("duration",), "budget-huge", "budget"),
]
for c in BUDGET_CASES:
    c.group = "budget"

W = ("walk", "--scenario")
CLI_CASES = [
    Case(
        "scen-missing",
        "scenario file missing",
        "cli",
        2,
        ("not found",),
        None,
        (*W, "{tmp}/nope.toml", "--out", "{out}", "--quiet"),
    ),
    Case(
        "scen-dir",
        "scenario path a directory",
        "cli",
        2,
        ("directory",),
        None,
        (*W, "{tmp}", "--out", "{out}", "--quiet"),
    ),
    Case(
        "scen-name",
        "unknown built-in scenario",
        "cli",
        2,
        ("report",),
        None,
        (*W, "reprot", "--out", "{out}", "--quiet"),
    ),
    Case(
        "scen-empty-name",
        "empty --scenario",
        "cli",
        2,
        ("scenario",),
        None,
        (*W, "", "--out", "{out}", "--quiet"),
    ),
    Case(
        "solver",
        "unknown --solver",
        "cli",
        2,
        ("solver",),
        BASE,
        (*W, "{toml}", "--out", "{out}", "--quiet", "--solver", "cplex"),
    ),
    Case(
        "planner",
        "unknown --planner",
        "cli",
        2,
        ("planner",),
        BASE,
        (*W, "{toml}", "--out", "{out}", "--planner", "magic"),
        needs="cli-parser",
    ),
    Case(
        "no-out",
        "walk without --out",
        "cli",
        2,
        ("--out",),
        BASE,
        (*W, "{toml}"),
        needs="cli-parser",
    ),
    Case("no-command", "no sub-command", "cli", 2, (), None, (), needs="cli-parser"),
    Case(
        "out-file",
        "--out is a file",
        "cli",
        2,
        ("--out",),
        BASE,
        (*W, "{toml}", "--out", "{toml}", "--quiet"),
        needs="out",
    ),
    Case(
        "out-empty",
        "--out ''",
        "cli",
        2,
        ("--out",),
        BASE,
        (*W, "{toml}", "--out", "", "--quiet"),
        needs="out",
    ),
    Case(
        "out-unwritable",
        "--out not creatable",
        "cli",
        2,
        ("--out",),
        BASE,
        (*W, "{toml}", "--out", "/proc/centauro-gait-out", "--quiet"),
        needs="out",
    ),
    Case(
        "out-under-file",
        "--out inside a file",
        "cli",
        2,
        ("--out",),
        BASE,
        (*W, "{toml}", "--out", "{toml}/sub", "--quiet"),
        needs="out",
    ),
    Case(
        "force-flag",
        "--force with a missing scenario",
        "cli",
        2,
        ("not found",),
        None,
        (*W, "{tmp}/nope.toml", "--out", "{out}", "--quiet", "--force"),
        needs="force",
    ),
    Case(
        "ik-missing-dir",
        "ik on a missing directory",
        "cli",
        2,
        ("nope", "run directory"),
        None,
        ("ik", "{tmp}/nope", "--quiet"),
    ),
    Case(
        "sim-missing-dir",
        "simulate on a missing directory",
        "cli",
        2,
        ("nope", "run directory"),
        None,
        ("simulate", "{tmp}/nope", "--quiet"),
    ),
    Case(
        "ik-file",
        "ik on a file",
        "cli",
        2,
        ("s.toml", "run directory"),
        BASE,
        ("ik", "{toml}", "--quiet"),
    ),
    Case(
        "sim-duration",
        "simulate --duration -1",
        "cli",
        2,
        ("duration",),
        None,
        ("simulate", "{run}", "--quiet", "--duration", "-1"),
        needs="run-dir",
    ),
]

IK, SIM = ("ik", "{run}", "--quiet", "--no-plots"), ("simulate", "{run}", "--quiet", "--no-plots")


def _rf(id_, what, file, content, needle, args, needs=None):
    return Case(id_, what, "run-file", 2, needle, None, args, (file, content), needs)


RUN_FILE_CASES = [
    _rf("traj-missing", "trajectory.npz missing", "trajectory.npz", None, ("trajectory.npz",), IK),
    _rf("traj-empty", "trajectory.npz empty", "trajectory.npz", b"", ("trajectory.npz",), IK),
    _rf("traj-half", "trajectory.npz truncated", "trajectory.npz", "half", ("trajectory.npz",), IK),
    _rf(
        "traj-csv",
        "trajectory.npz not an archive",
        "trajectory.npz",
        b"t,c\n0,1\n",
        ("trajectory.npz",),
        IK,
    ),
    _rf(
        "traj-pickle",
        "trajectory.npz with pickled data",
        "trajectory.npz",
        "pickle",
        ("trajectory.npz",),
        IK,
    ),
    _rf("summ-missing", "summary.json missing", "summary.json", None, ("summary.json",), IK),
    _rf("summ-half", "summary.json truncated", "summary.json", "half", ("summary.json",), IK),
    _rf("summ-empty", "summary.json empty", "summary.json", b"", ("summary.json",), IK),
    _rf("summ-list", "summary.json a list", "summary.json", b"[1, 2]", ("summary.json",), IK),
    _rf(
        "summ-param",
        "summary.json with a bad parameter",
        "summary.json",
        b'{"format_version": 1, "params": {"h": -1}}',
        ("summary.json", "h"),
        IK,
    ),
    _rf("joints-missing", "joints.npz missing", "joints.npz", None, ("joints.npz",), SIM),
    _rf("joints-empty", "joints.npz empty", "joints.npz", b"", ("joints.npz",), SIM),
    _rf("joints-half", "joints.npz truncated", "joints.npz", "half", ("joints.npz",), SIM),
    _rf(
        "joints-garbage",
        "joints.npz garbage",
        "joints.npz",
        b"\x00garbage" * 40,
        ("joints.npz",),
        SIM,
    ),
    _rf(
        "joints-pickle",
        "joints.npz with pickled data",
        "joints.npz",
        "pickle",
        ("joints.npz",),
        SIM,
    ),
    _rf(
        "traj-other-run",
        "trajectory.npz of another run (ik)",
        "trajectory.npz",
        "other",
        ("trajectory.npz",),
        IK,
        "run-dir",
    ),
    _rf(
        "joints-other-run",
        "trajectory.npz of another run (simulate)",
        "trajectory.npz",
        "other",
        ("trajectory.npz",),
        SIM,
        "run-dir",
    ),
]

PUSH_BIG = BASE + "[[push]]\nstart = 0.5\nduration = 0.5\nforce = [0.0, -3000.0]\n"
SPECIAL_CASES = [
    Case(
        "stale-joints",
        "re-walk keeps the older joints.npz, simulate plays it",
        "run-file",
        2,
        ("joints.npz",),
        None,
        SIM,
        needs="run-dir",
        special="stale",
    ),
    Case(
        "concurrent",
        "two walks to one --out at once: one refuses",
        "concurrency",
        2,
        (),
        BASE.replace("2.0", "4.0"),
        needs="lock",
        special="concurrent",
    ),
    Case(
        "sigint",
        "SIGINT during start-up",
        "interrupt",
        130,
        ("interrupted",),
        BASE,
        needs="interrupt",
        special="sigint",
    ),
    Case(
        "fall",
        "a 3000 N push: the robot falls (exit 3)",
        "exit-code",
        3,
        ("fall",),
        PUSH_BIG,
        needs="exit-codes",
    ),
    Case(
        "qp-fail",
        "recovery off and a 0.16 m ZMP margin: the first swing's QP has no solution, exit 4",
        "exit-code",
        4,
        (),
        'duration = 3.0\n[params]\nrecovery = "off"\nzmp_margin = 0.16\n' + SEG,
        needs="exit-codes",
    ),
]

ACCEPTED_CASES = [
    Case(
        "M-whole",
        "M = 40.0, M_P = 2.0 (whole floats)",
        "accepted",
        0,
        (),
        "duration = 0.5\n[params]\nM = 40.0\nM_P = 2.0\n" + SEG,
    ),
    Case(
        "push-past-end",
        "a push running past the end",
        "accepted",
        0,
        (),
        "duration = 0.5\n" + SEG + "[[push]]\nstart = 0.4\nduration = 1.0\nforce = [0, 20]\n",
    ),
    Case(
        "one-knot",
        "duration = dt (one knot, plots on)",
        "accepted",
        0,
        (),
        "duration = 0.05\n" + SEG,
        ("walk", "--scenario", "{toml}", "--out", "{out}", "--quiet"),
    ),
]

CASES: list[Case] = [
    *SCENARIO_CASES, *PUSH_CASES, *SEGMENT_CASES, *PARAM_CASES, *BUDGET_CASES, *CLI_CASES,
    *RUN_FILE_CASES, *SPECIAL_CASES, *ACCEPTED_CASES,
]  # fmt: skip
for c in CASES:
    if c.toml is not None and c.group != "accepted" and "--no-plots" not in c.args:
        if c.args[:1] == ("walk",) and c.id != "short":
            c.args = (*c.args, "--no-plots")


# ------------------------------------------------------------------ running the cases
def _run(args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env
    )


def prepare(root: Path) -> dict[str, Path]:
    """Two finished runs (walk + ik) of different 1 s walks, copied by the run-file cases."""
    runs = {}
    for name, v in (("a", "[0.1, 0.0]"), ("b", "[0.0, 0.05]")):
        toml = root / f"{name}.toml"
        toml.write_text(f"duration = 1.0\n[[segment]]\nstart = 0.0\nv = {v}\n")
        out = root / f"run_{name}"
        for args in (
            ("walk", "--scenario", str(toml), "--out", str(out), "--quiet", "--no-plots"),
            ("ik", str(out), "--quiet", "--no-plots"),
        ):
            res = _run(args)
            if res.returncode != 0:
                raise SystemExit(f"preparing {out}: {' '.join(args)}: {res.stderr.strip()}")
        runs[name] = out
    return runs


def _mutate(run: Path, file: str, content, other: Path) -> None:
    path = run / file
    if content is None:
        path.unlink()
    elif content == "half":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif content == "pickle":
        with open(path, "wb") as f:
            np.savez(f, t=np.array([{"a": 1}, None], dtype=object))
    elif content == "other":
        shutil.copy2(other / file, path)
    else:
        path.write_bytes(content)


def _fill(args, subst) -> list[str]:
    return [a.format(**subst) for a in args]


def _special(case: Case, subst: dict, runs: dict) -> tuple[int, str, str]:
    """(exit code, stderr, stdout) of the checked command of a multi-step case."""
    tmp = Path(subst["tmp"])
    if case.special == "stale":
        # a walk with joints.npz, then a walk of another scenario into the same directory
        res = _run(("walk", "--scenario", str(tmp / "b.toml"), "--out", subst["run"], "--quiet",
                    "--no-plots"))  # fmt: skip
        if res.returncode != 0:
            return res.returncode, res.stderr, res.stdout
        res = _run(_fill(case.args, subst))
        return res.returncode, res.stderr, res.stdout
    if case.special == "concurrent":
        args = _fill(case.args, subst)
        env = dict(os.environ, MPLBACKEND="Agg")
        procs = [subprocess.Popen([*CLI, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, env=env) for _ in range(2)]  # fmt: skip
        outs = [(p.wait(timeout=300), *p.communicate()) for p in procs]
        codes = sorted(o[0] for o in outs)
        if codes != [0, 2]:
            return codes[-1] if codes[-1] else -1, "; ".join(o[1].strip() for o in outs), ""
        return 2, next(o[2] for o in outs if o[0] == 2), ""
    if case.special == "sigint":
        env = dict(os.environ, MPLBACKEND="Agg")
        p = subprocess.Popen([*CLI, *_fill(case.args, subst)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
        time.sleep(0.4)  # inside the imports
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=300)
        return p.returncode, err, out
    raise ValueError(case.special)


def run_case(case: Case, runs: dict[str, Path], root: Path) -> dict:
    """Run one case in a fresh temporary directory; its result (exit, stderr line, verdict)."""
    with tempfile.TemporaryDirectory(dir=root) as d:
        tmp = Path(d)
        subst = {"tmp": d, "out": str(tmp / "out"), "toml": str(tmp / "s.toml")}
        if case.toml is not None:
            data = case.toml if isinstance(case.toml, bytes) else case.toml.encode()
            Path(subst["toml"]).write_bytes(data)
        if "{run}" in " ".join(case.args) or case.mutate or case.special == "stale":
            shutil.copytree(runs["a"], tmp / "run")
            shutil.copy2(root / "b.toml", tmp / "b.toml")
            subst["run"] = str(tmp / "run")
            if case.mutate:
                _mutate(tmp / "run", *case.mutate, other=runs["b"])
        t0 = time.perf_counter()
        if case.special:
            code, err, out = _special(case, subst, runs)
        else:
            res = _run(_fill(case.args, subst))
            code, err, out = res.returncode, res.stderr, res.stdout
        elapsed = time.perf_counter() - t0
        err = err.replace(d, "TMP")
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    problems = []
    if code != case.expect:
        problems.append(f"exit {code}, expected {case.expect}")
    if "Traceback" in err or "Traceback" in out:
        problems.append("traceback")
    if case.expect != 0 and len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr")
    missing = [w for w in case.needle if w.lower() not in err.lower()]
    if missing:
        problems.append(f"stderr lacks {missing}")
    return {
        "exit": code,
        "stderr": lines[-1][:300] if lines else "",
        "lines": len(lines),
        "traceback": "Traceback" in err or "Traceback" in out,
        "seconds": round(elapsed, 2),
        "ok": not problems,
        "problems": problems,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the results to this JSON file")
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once")
    ap.add_argument("-k", default="", help="only the cases whose id or group contains this")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if args.k in c.id or args.k in c.group]
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids)), "duplicate case ids"
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        runs = prepare(root)
        with ThreadPoolExecutor(args.jobs) as pool:
            for case, res in zip(cases, pool.map(lambda c: run_case(c, runs, root), cases),
                                 strict=True):  # fmt: skip
                case.result = res
    print("| id | bad input | needs | expected | exit | lines | verdict | stderr |")
    print("|---|---|---|---|---|---|---|---|")
    for c in cases:
        r = c.result
        verdict = "ok" if r["ok"] else "**FAIL**: " + ", ".join(r["problems"])
        msg = r["stderr"].replace("|", "\\|")
        print(f"| {c.id} | {c.what} | {c.needs or ''} | {c.expect} | {r['exit']} | {r['lines']} "
              f"| {verdict} | `{msg}` |")  # fmt: skip
    counts = _counts(cases)
    print(json.dumps(counts))
    if args.json:
        rows = [{k: v for k, v in asdict(c).items() if k not in ("toml", "mutate")} for c in cases]
        for row, c in zip(rows, cases, strict=True):
            row["toml"] = c.toml if isinstance(c.toml, str) or c.toml is None else repr(c.toml)
            row["mutate"] = None if c.mutate is None else [c.mutate[0], repr(c.mutate[1])]
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"counts": counts, "cases": rows}, indent=1) + "\n")
    return 0 if counts["failed"] == 0 else 1


def _counts(cases: list[Case]) -> dict:
    bad = [c for c in cases if c.expect != 0]
    out = {
        "cases": len(cases),
        "bad_inputs": len(bad),
        "exit_2": sum(c.expect == 2 for c in cases),
        "accepted_edge_cases": len(cases) - len(bad),
        "passed": sum(c.result["ok"] for c in cases),
        "failed": sum(not c.result["ok"] for c in cases),
        "tracebacks": sum(c.result["traceback"] for c in cases),
        "failed_in_place": sorted(c.id for c in cases if not c.result["ok"] and not c.needs),
    }
    needs = sorted({c.needs for c in cases if c.needs})
    out["failed_by_needs"] = {
        n: sorted(c.id for c in cases if c.needs == n and not c.result["ok"]) for n in needs
    }
    return out


if __name__ == "__main__":
    sys.exit(main())

"""Every bad input we refuse, and the message it gets (markdown table for docs/robustness.md).

python benchmarks/bad_inputs.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from centauro_gait import CentauroGaitError, Params, WalkingMPC
from centauro_gait.runs.joints import read_joints
from centauro_gait.runs.summary import read_params
from centauro_gait.runs.trajectory import read_trajectory
from centauro_gait.scenario import scenario_from_dict

SEG = [{"start": 0.0, "v": [0.1, 0.0]}]

CASES = [
    ("state with NaN", lambda: WalkingMPC().step(np.full(6, np.nan), np.zeros(2))),
    ("state of wrong shape", lambda: WalkingMPC().step(np.zeros(5), np.zeros(2))),
    ("v_ref with inf", lambda: WalkingMPC().step(np.zeros(6), np.array([np.inf, 0.0]))),
    ("v_ref of wrong shape", lambda: WalkingMPC().step(np.zeros(6), np.zeros(3))),
    ("dt <= 0", lambda: Params(dt=-0.05)),
    ("T <= 0", lambda: Params(T=0.0)),
    ("h <= 0", lambda: Params(h=0.0)),
    ("mass <= 0", lambda: Params(mass=-1.0)),
    ("horizon too short for the gait", lambda: Params(M=5)),
    ("M_P too small for the horizon", lambda: Params(M=40, T=1.0, M_P=1)),
    ("beta < 0.75", lambda: Params(beta=0.7)),
    ("beta >= 1", lambda: Params(beta=1.0)),
    ("alpha outside (0, 1)", lambda: Params(alpha=1.2)),
    ("unknown partition", lambda: Params(partition="diagonal")),
    ("unknown support", lambda: Params(support="square")),
    ("unknown solver", lambda: WalkingMPC(solver="cplex")),
    ("footspan bounds exclude the nominal stance", lambda: Params(footspan_lr_max=(0.3, 0.4))),
    ("negative weight", lambda: Params(w_footstep=-1.0)),
    ("NaN parameter", lambda: Params(h=float("nan"))),
    ("unknown parameter", lambda: Params().replace(omega=3.0)),
    ("scenario: missing duration", lambda: scenario_from_dict({"segment": SEG})),
    ("scenario: negative duration", lambda: scenario_from_dict({"duration": -1, "segment": SEG})),
    ("scenario: unknown key", lambda: scenario_from_dict({"duration": 5, "x": 1, "segment": SEG})),
    (
        "scenario: first segment not at 0",
        lambda: scenario_from_dict({"duration": 5, "segment": [{"start": 1.0, "v": [0, 0]}]}),
    ),
    (
        "scenario: unordered / overlapping segments",
        lambda: scenario_from_dict(
            {"duration": 5, "segment": [{"start": 0.0, "v": [0, 0]}, {"start": 0.0, "v": [1, 0]}]}
        ),
    ),
    (
        "scenario: push with negative duration",
        lambda: scenario_from_dict(
            {"duration": 5, "segment": SEG, "push": [{"start": 1, "duration": -1, "force": [0, 1]}]}
        ),
    ),
    (
        "scenario: bad parameter override",
        lambda: scenario_from_dict({"duration": 5, "segment": SEG, "params": {"beta": 0.5}}),
    ),
]


#: (what, file name, content written; None: no file) of the run-file cases.
RUN_FILES = [
    ("trajectory.npz missing", "trajectory.npz", None),
    ("trajectory.npz not an archive", "trajectory.npz", b"t,com\n0,1\n"),
    ("trajectory.npz truncated", "trajectory.npz", b"PK\x03\x04\x14\x00"),
    ("trajectory.npz without format_version", "trajectory.npz", "arrays"),
    ("joints.npz missing", "joints.npz", None),
    ("summary.json truncated", "summary.json", b'{"format_version": 1, "params": {'),
    (
        "summary.json with a bad parameter",
        "summary.json",
        b'{"format_version": 1, "params": {"h": -1}}',
    ),
]
READERS = {
    "trajectory.npz": read_trajectory,
    "joints.npz": read_joints,
    "summary.json": read_params,
}


def run_file_case(name: str, content) -> str:
    """Message of the reader of ``name`` on that content (run directory shown as DIR)."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / name
        if content == "arrays":
            np.savez(path, t=np.zeros(1))
        elif content is not None:
            path.write_bytes(content)
        try:
            READERS[name](d)
        except CentauroGaitError as exc:
            return f"`{type(exc).__name__}: {str(exc).replace(d, 'DIR')}`"
    return "**accepted (bug)**"


def cli_case() -> str:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "bad.toml"
        f.write_text("duration = 5\n[[segment]]\nstart = 0.0\nv = [0.1]\n")
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "centauro_gait.cli",
                "walk",
                "--scenario",
                str(f),
                "--out",
                d,
                "--quiet",
            ],
            capture_output=True,
            text=True,
        )
        return f"exit {res.returncode}: `{res.stderr.strip()}`"


def main() -> None:
    print("| bad input | message |\n|---|---|")
    for name, fn in CASES:
        try:
            fn()
            msg = "**accepted (bug)**"
        except CentauroGaitError as exc:
            msg = f"`{type(exc).__name__}: {exc}`"
        print(f"| {name} | {msg} |")
    for what, name, content in RUN_FILES:
        print(f"| {what} | {run_file_case(name, content)} |")
    print(f"| CLI: scenario file with `v = [0.1]` | {cli_case()} |")


if __name__ == "__main__":
    main()

"""``python -m centauro_gait.viewer view DIR ...``: bad input gives one line and status 2; the
live viewer serves the page until SIGINT (status 130, the server stopped)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import viewer_run  # the run directory and the fixtures of the viewer tests

run_dir = viewer_run.run_dir

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _view(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "centauro_gait.viewer", "view", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=120)


def _copy(run_dir: Path, dest: Path, skip: tuple[str, ...] = ()) -> Path:
    dest.mkdir()
    for p in run_dir.iterdir():
        if p.is_file() and p.name not in skip:
            (dest / p.name).write_bytes(p.read_bytes())
    return dest


def _one_error_line(res: subprocess.CompletedProcess, *needles: str) -> str:
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith("centauro-gait: error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def test_bad_run_dir_one_line_status_2(run_dir, tmp_path):
    """Through ``python -m centauro_gait.viewer``: a missing directory, joints.npz, sim.npz;
    a corrupt joints.npz; an unknown option."""
    out = str(tmp_path / "w.html")
    _one_error_line(_view(str(tmp_path / "missing"), "--html", out), "missing", "run directory")
    no_joints = _copy(run_dir, tmp_path / "no_joints", skip=("joints.npz",))
    _one_error_line(_view(str(no_joints), "--html", out), "joints.npz", "not found")
    corrupt = _copy(run_dir, tmp_path / "corrupt")
    (corrupt / "joints.npz").write_bytes((run_dir / "joints.npz").read_bytes()[:200])
    _one_error_line(_view(str(corrupt), "--html", out), "joints.npz", "corrupt")
    _one_error_line(_view(str(run_dir), "--colour", "red"), "unrecognized", "--colour")
    assert not Path(out).exists()


def _main(capsys, *args: str) -> subprocess.CompletedProcess:
    """``main`` of ``python -m centauro_gait.viewer`` in this process (the model stays loaded)."""
    from centauro_gait.viewer.__main__ import main

    try:
        code = main(["view", *args])
    except SystemExit as exc:  # argparse
        code = exc.code
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, cap.out, cap.err)


def test_bad_options_one_line_status_2(run_dir, tmp_path, capsys):
    out = str(tmp_path / "w.html")
    no_joints = _copy(run_dir, tmp_path / "no_joints", skip=("joints.npz",))
    _one_error_line(_main(capsys, str(no_joints), "--source", "sim", "--html", out), "sim.npz")
    _one_error_line(_main(capsys, str(run_dir), "--fps", "0", "--html", out), "--fps", "[1, 100]")
    _one_error_line(_main(capsys, str(run_dir), "--source", "mpc"), "--source", "joints", "sim")
    _one_error_line(_main(capsys, str(run_dir), "--html", str(tmp_path)), "not a directory")
    missing_parent = str(tmp_path / "nowhere" / "w.html")
    _one_error_line(_main(capsys, str(run_dir), "--html", missing_parent), "does not exist")
    assert not Path(out).exists()


def test_html_written_and_said(run_dir, tmp_path, capsys):
    out = tmp_path / "walk.html"
    res = _main(capsys, str(run_dir), "--html", str(out), "--fps", "4")
    assert res.returncode == 0, res.stderr
    size = out.stat().st_size
    m = re.search(r"\(([\d.]+) MB: (\d+) frames at 4 fps", res.stdout)
    assert m and float(m.group(1)) == pytest.approx(size / 1e6, abs=0.05)
    assert int(m.group(2)) == 13  # 3 s at 4 fps: 0, 0.25, ..., 2.75 s and the last sample
    assert _main(capsys, str(run_dir), "--html", str(out), "--quiet").stdout == ""


def test_live_viewer_serves_until_sigint(run_dir):
    cmd = [sys.executable, "-m", "centauro_gait.viewer", "view", str(run_dir)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())  # fmt: skip
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, proc.stderr.read()
            m = re.match(r"viewing .* at (http://\S+)", line)
            url = m.group(1) if m else None
        assert url, "no URL printed"
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and b"MeshCat" in r.read()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 130
        assert proc.stderr.read().strip().splitlines()[-1] == "centauro-gait: interrupted"
        with pytest.raises(OSError):  # the MeshCat server is gone with it
            urllib.request.urlopen(url, timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

"""Helpers of the study tests: child processes (``sweep``, ``dask scheduler``/``worker``) and
row comparison."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from centauro_gait.studies.table import RUN_COLUMNS

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "examples" / "studies" / "smoke.toml"
SRC = Path(__import__("centauro_gait").__file__).resolve().parents[1]


def env() -> dict[str, str]:
    """The environment of child processes: this copy of the package first on the path."""
    path = os.environ.get("PYTHONPATH", "")
    return dict(os.environ, PYTHONPATH=f"{SRC}{os.pathsep}{path}", MPLBACKEND="Agg")


def comparable(rows: list[dict]) -> dict[str, dict]:
    """Rows by key without the wall-clock columns (``table.RUN_COLUMNS``)."""
    out = {}
    for r in rows:
        assert r["key"] not in out, f"row {r['key']} twice"
        out[r["key"]] = {k: v for k, v in r.items() if k not in RUN_COLUMNS}
    return out


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def sweep(*args: str, **kw) -> subprocess.Popen:
    """``python -m centauro_gait.studies sweep ARGS`` as a child process (stdout/err piped).

    The child's SIGINT is the default (as for a command run in a terminal): a child inherits an
    ignored SIGINT (pytest started in the background by a shell without job control), and
    Python then never raises KeyboardInterrupt, so a SIGINT sent to it would do nothing."""
    cmd = [sys.executable, "-m", "centauro_gait.studies", "sweep", *args]
    return subprocess.Popen(
        cmd,
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
        **kw,
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("dask")
    return [found] if found else [sys.executable, "-m", "dask"]


class DaskProcesses:
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (each its own session, so
    a worker is killed with its nanny and children)."""

    def __init__(self, n_workers: int = 2):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        common = dict(env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.scheduler = subprocess.Popen(
            _dask()
            + ["scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"],
            start_new_session=True,
            **common,
        )
        self.workers = [
            subprocess.Popen(
                _dask()
                + [
                    "worker",
                    self.address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                    "--death-timeout",
                    "60",
                ],
                start_new_session=True,
                **common,
            )
            for i in range(n_workers)
        ]
        self.wait_for(n_workers)

    def wait_for(self, n: int, timeout: float = 90.0) -> None:
        from distributed import Client

        with Client(self.address, timeout=f"{timeout}s") as cl:
            cl.wait_for_workers(n, timeout=timeout)

    def worker_pids(self) -> set[int]:
        from distributed import Client

        with Client(self.address, timeout="30s") as cl:
            return set(cl.run(os.getpid).values())

    def kill_worker(self, i: int) -> None:
        os.killpg(self.workers[i].pid, 9)
        self.workers[i].wait(timeout=30)

    def close(self) -> None:
        for p in self.workers + [self.scheduler]:
            if p.poll() is None:
                os.killpg(p.pid, 15)
        deadline = time.monotonic() + 20
        for p in self.workers + [self.scheduler]:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)
                p.wait(timeout=10)

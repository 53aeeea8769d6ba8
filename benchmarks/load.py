"""The machine's load for the benchmarks' data files: ``uptime``'s line (the machines are
shared; every figure is quoted with the load it was measured at)."""

from __future__ import annotations

import subprocess


def uptime() -> str:
    """``uptime``'s output line, or "" where the command is missing."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:  # pragma: no cover
        return ""

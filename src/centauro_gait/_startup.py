"""SIGINT during the command line's start-up: one line and exit status 130, no traceback.

Imported first by the package (``centauro_gait/__init__.py``), so it is in place while the
package's dependencies load; it acts only in a ``centauro-gait`` process (the console script
or ``python -m centauro_gait.cli``), never in a program importing the library.
:func:`centauro_gait.cli.main` gives SIGINT back to Python (KeyboardInterrupt) once it runs.
"""

from __future__ import annotations

import os
import signal
import sys


def _cli_process() -> bool:
    """True in the ``centauro-gait`` console script or ``python -m centauro_gait.cli``."""
    argv = list(getattr(sys, "orig_argv", ()) or sys.argv)
    if any(os.path.basename(a) == "centauro-gait" for a in argv[:2]):
        return True
    pairs = zip(argv, argv[1:], strict=False)
    return any(a == "-m" and b in ("centauro_gait.cli", "centauro_gait") for a, b in pairs)


def _interrupted(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
    try:
        os.write(2, b"centauro-gait: interrupted\n")
    finally:
        os._exit(130)


_interrupted.centauro_startup = True  # recognised (and replaced) by cli.main

if _cli_process() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _interrupted)

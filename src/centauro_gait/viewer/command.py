"""``centauro-gait view DIR [--html FILE] [--source joints|sim] [--fps N] [--quiet]``.

Without ``--html``: a live MeshCat viewer (a local server MeshCat starts; its URL is printed)
of the walk in ``DIR``, served until Ctrl-C (exit status 130, the server stopped). With
``--html FILE``: the same scene written to one self-contained HTML file (atomically), which
opens offline in any browser; ``FILE#t=S`` opens it paused at S seconds.

Errors (a missing directory, run file or extra, a bad option) raise
:class:`~centauro_gait.exceptions.CentauroGaitError` subclasses that the command line prints
as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from ..exceptions import ParameterError
from .animation import DEFAULT_FPS, FPS_RANGE, SOURCES, check_fps

HELP = "show the walk in DIR in 3-D in the browser (MeshCat), or write it as one HTML file"


def add_parser(subparsers, **kwargs) -> argparse.ArgumentParser:
    """Add the ``view`` command to ``subparsers`` (of ``argparse``; ``kwargs`` go to its
    ``add_parser``, e.g. ``epilog``); return its parser."""
    kwargs.setdefault("description", __doc__.split("\n\n")[1])
    p = subparsers.add_parser("view", help=HELP, **kwargs)
    p.add_argument("dir", help="run directory with trajectory.npz and joints.npz (or sim.npz)")
    p.add_argument(
        "--html",
        metavar="FILE",
        default=None,
        help="write a self-contained HTML file instead of serving a live viewer",
    )
    p.add_argument(
        "--source",
        choices=SOURCES,
        default="joints",
        help="configurations of joints.npz (the IK, default) or sim.npz (the MuJoCo check)",
    )
    p.add_argument(
        "--fps",
        type=float,
        default=DEFAULT_FPS,
        help=f"animation frames per second, in [{FPS_RANGE[0]:g}, {FPS_RANGE[1]:g}] "
        f"(default {DEFAULT_FPS:g}; the browser interpolates between frames)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)
    return p


def _check_dir(value: str) -> Path:
    d = Path(value)
    if not value.strip() or not d.is_dir():
        raise ParameterError(f"DIR {value!r} must be an existing run directory")
    return d


def _check_html(value: str) -> Path:
    """The ``--html`` file: not a directory, in an existing writable directory."""
    out = Path(value)
    if not value.strip() or out.is_dir():
        raise ParameterError(f"--html {value!r} must name a file, not a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"--html {value}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"--html {value}: the directory {parent} is not writable")
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``view``; return the exit status (0; KeyboardInterrupt from the live viewer)."""
    run_dir = _check_dir(args.dir)
    fps = check_fps(args.fps)
    if args.html is not None:
        return _write(run_dir, _check_html(args.html), args.source, fps, args.quiet)
    return _serve(run_dir, args.source, fps, args.quiet)


def _write(run_dir: Path, out: Path, source: str, fps: float, quiet: bool) -> int:
    from .export import write_html

    st = write_html(run_dir, out, source, fps)
    if not quiet:
        print(
            f"wrote {st.path} ({st.size / 1e6:.1f} MB: {st.n_frames} frames at {st.fps:g} fps, "
            f"{st.n_meshes} meshes) in {st.seconds:.1f} s; open it in a browser "
            f"({st.path.name}#t=S opens it paused at S s)"
        )
    return 0


def _serve(run_dir: Path, source: str, fps: float, quiet: bool) -> int:
    """Draw into a live MeshCat server and wait for Ctrl-C (re-raised, server stopped)."""
    from .animation import load_view
    from .scene import draw_walk, import_meshcat

    meshcat, _, _ = import_meshcat()
    data = load_view(run_dir, source, fps)  # every file checked before the server starts
    vis = meshcat.Visualizer()
    try:
        draw_walk(vis, data)
        if not quiet:
            print(
                f"viewing {run_dir} ({data.source}, {data.n_frames} frames at {fps:g} fps) at "
                f"{vis.url()} : Controls > Animations to play, pause and scrub; Ctrl-C to stop",
                flush=True,
            )
        while True:
            time.sleep(3600.0)
    finally:
        _stop(vis)


def _stop(vis) -> None:
    """Stop the MeshCat server subprocess of ``vis`` (if it started one)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except Exception:  # noqa: BLE001 - still running: force it
            proc.kill()
            proc.wait()

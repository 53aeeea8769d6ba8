"""Screenshots of the viewer's HTML in a headless Chromium (for the tests and the docs).

One browser process loads the page once; each screenshot then sets the time and the robot's
visibility through the page's ``centauroShow(t, robot)`` (see
:mod:`centauro_gait.viewer.export`) and waits for the frame to be drawn, over the Chrome
DevTools protocol (a websocket, through tornado, a dependency of meshcat). The time shown is
thus the one asked for, not how long the browser happened to run. Chromium renders WebGL
without a GPU through SwiftShader.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import CentauroGaitError

#: Executables tried, in order, on PATH.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
#: Wall-clock limits (s): browser start, page load (parsing the HTML, building the scene).
START_TIMEOUT_S, LOAD_TIMEOUT_S = 60.0, 120.0
_FLAGS = (
    "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader", "--hide-scrollbars", "--no-first-run", "--mute-audio",
    "--remote-debugging-port=0", "--remote-allow-origins=*",
)  # fmt: skip


def find_browser() -> str | None:
    """Path of the first of :data:`BROWSERS` on PATH, None if there is none."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass(frozen=True)
class Shot:
    """One screenshot to take.

    Attributes:
        out: PNG file to write.
        t: Time of the animation shown (s from its first frame); None: leave it as it is.
        robot: False hides the robot (the markers stay).
    """

    out: Path
    t: float | None = None
    robot: bool = True


def screenshots(
    html: Path | str, shots: list[Shot], size: tuple[int, int] = (800, 600), browser=None
) -> list[Path]:
    """Take ``shots`` of the HTML file ``html`` (``size``: width, height in pixels) in one
    headless browser; return the PNG paths.

    Raises:
        CentauroGaitError: no browser found, it did not start, or the page did not load.
    """
    exe = browser or find_browser()
    if exe is None:
        raise CentauroGaitError(f"no headless browser found on PATH (tried {', '.join(BROWSERS)})")
    tmp = tempfile.mkdtemp(prefix="centauro-browser-")  # the browser's own profile
    try:
        cmd = [exe, *_FLAGS, f"--user-data-dir={tmp}", f"--window-size={size[0]},{size[1]}"]
        proc = subprocess.Popen(
            [*cmd, "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # its helper processes in one group, stopped together
        )
        try:
            ws_url = _page_socket(Path(tmp) / "DevToolsActivePort", proc, exe)
            url = Path(html).resolve().as_uri()
            asyncio.run(_take(ws_url, url, shots, size))
        finally:
            _stop(proc)
    finally:
        _remove_profile(Path(tmp))
    return [Path(s.out) for s in shots]


def _stop(proc: subprocess.Popen) -> None:
    """Stop the browser and the helper processes of its group (renderer, GPU, crash handler).

    Terminating the main process alone left helpers writing into the profile directory while
    it was removed (a CI run failed with "Directory not empty: 'Default'")."""
    group = hasattr(os, "killpg")

    def signal_all(sig) -> None:
        try:
            os.killpg(proc.pid, sig) if group else proc.send_signal(sig)
        except (ProcessLookupError, PermissionError):
            pass

    signal_all(signal.SIGTERM)
    try:
        proc.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        signal_all(signal.SIGKILL)
        proc.wait()
    signal_all(signal.SIGKILL)  # helpers that outlived the main process


def _remove_profile(path: Path) -> None:
    """Remove the browser's profile directory; a helper still exiting may write into it for a
    moment, so a few retries (0.1 s apart) before leaving whatever is left in the temp dir."""
    for _ in range(30):
        try:
            shutil.rmtree(path)
            return
        except FileNotFoundError:
            return
        except OSError:
            time.sleep(0.1)
    shutil.rmtree(path, ignore_errors=True)


def _page_socket(port_file: Path, proc: subprocess.Popen, exe: str) -> str:
    """The DevTools websocket of the browser's first page (its port from ``port_file``)."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise CentauroGaitError(f"{exe} exited with status {proc.returncode} at start")
        lines = port_file.read_text().split() if port_file.is_file() else []
        if lines:
            with urllib.request.urlopen(f"http://127.0.0.1:{lines[0]}/json/list") as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            if pages:
                return pages[0]["webSocketDebuggerUrl"]
        time.sleep(0.1)
    raise CentauroGaitError(f"{exe} did not start within {START_TIMEOUT_S:g} s")


async def _take(ws_url: str, url: str, shots: list[Shot], size: tuple[int, int]) -> None:
    from tornado.websocket import websocket_connect

    conn = await websocket_connect(ws_url, max_message_size=256 * 2**20)
    ids = itertools.count(1)
    errors: list[str] = []  # uncaught exceptions of the page

    async def call(method: str, **params):
        n = next(ids)
        conn.write_message(json.dumps({"id": n, "method": method, "params": params}))
        while True:
            msg = await conn.read_message()
            if msg is None:
                raise CentauroGaitError("the browser closed the DevTools connection")
            reply = json.loads(msg)
            if reply.get("method") == "Runtime.exceptionThrown":
                details = reply["params"]["exceptionDetails"]
                errors.append(details.get("exception", {}).get("description") or details["text"])
            if reply.get("id") == n:
                if "error" in reply:
                    raise CentauroGaitError(f"browser: {method}: {reply['error']}")
                return reply["result"]

    async def evaluate(expression: str):
        res = await call("Runtime.evaluate", expression=expression, awaitPromise=True,
                         returnByValue=True)  # fmt: skip
        if "exceptionDetails" in res:
            raise CentauroGaitError(f"page script failed: {res['exceptionDetails'].get('text')}")
        return res["result"].get("value")

    await call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1],
               deviceScaleFactor=1, mobile=False)  # fmt: skip
    await call("Runtime.enable")
    await call("Page.navigate", url=url)
    deadline = time.monotonic() + LOAD_TIMEOUT_S
    while not await evaluate("window.centauroReady === true"):
        if errors or time.monotonic() > deadline:  # an uncaught exception: it will not load
            why = f"a script failed: {errors[0].splitlines()[0]}" if errors else "timed out"
            raise CentauroGaitError(f"{url} did not load ({why})")
        await asyncio.sleep(0.1)
    for shot in shots:
        t = "null" if shot.t is None else repr(float(shot.t))
        await evaluate(f"centauroShow({t}, {'true' if shot.robot else 'false'})")
        png = await call("Page.captureScreenshot", format="png")
        Path(shot.out).write_bytes(base64.b64decode(png["data"]))
    conn.close()

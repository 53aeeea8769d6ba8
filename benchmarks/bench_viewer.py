"""Size and time of the viewer's HTML, and the screenshot of docs/viewer.md.

    centauro-gait walk --scenario report --out results/report --ik --no-plots
    python benchmarks/bench_viewer.py results/report [--json docs/data/viewer.json]
        [--png docs/img/viewer.png] [--html FILE] [--fps 5 10 25]

Times the reading of the robot's visual meshes (once per process); then for each frame
rate writes the HTML of the run (``centauro_gait.viewer.export.write_html``)
and records its size, the wall time, the frames and where the bytes go (MeshCat's JavaScript,
the meshes, the animation, the other commands). The first rate's HTML is kept (``--html``)
and photographed in headless Chromium at two times, side by side (``--png``). Also says what
the meshes would weigh as MeshCat's own ``static_html`` stores them (the STL file of every
geometry, base64), for comparison.
"""

from __future__ import annotations

import argparse
import base64
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from centauro_gait.viewer.browser import Shot, find_browser, screenshots
from centauro_gait.viewer.export import write_html
from centauro_gait.viewer.scene import robot_models

SHOT_TIMES = (8.0, 30.0)  # s: walking forward, walking left (the report scenario)
SHOT_SIZE = (800, 600)  # px, each


def breakdown(page: str) -> dict[str, int]:
    """Bytes of the page per part: MeshCat's JavaScript, the meshes, the animation (its
    arrays and its command), the other commands."""
    import umsgpack

    mesh = re.search(r"var MESH_DATA = (\[.*?\]);\n", page).group(1)
    arrays = re.search(r"var ARRAY_DATA = (\[.*?\]);\n", page).group(1)
    runs = re.findall(r'run\("([^"]+)"\);', page)
    kinds = [umsgpack.unpackb(base64.b64decode(b))["type"] for b in runs]
    anim = sum(len(b) for b, k in zip(runs, kinds, strict=True) if k == "set_animation")
    js = re.search(r"<script>(.*?)</script>", page, re.S).group(1)
    other = sum(len(b) for b in runs) - anim
    return {
        "meshcat_js": len(js),
        "meshes": len(mesh),
        "animation": anim + len(arrays),
        "other_commands": other,
    }


def static_html_meshes() -> int:
    """Bytes of the meshes as MeshCat's static_html would store them: every geometry's STL
    file, base64 (4/3 of its size)."""
    paths = [
        g.meshPath for g in robot_models()[1].geometryObjects if g.meshPath.lower().endswith(".stl")
    ]
    return int(sum(4 * ((Path(p).stat().st_size + 2) // 3) for p in paths))


def chromium_version() -> str | None:
    exe = find_browser()
    if exe is None:
        return None
    out = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    return out.stdout.strip() or None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--json", type=Path, default=Path("docs/data/viewer.json"))
    ap.add_argument("--png", type=Path, default=Path("docs/img/viewer.png"))
    ap.add_argument("--html", type=Path, default=None, help="keep the first rate's HTML here")
    ap.add_argument("--fps", type=float, nargs="+", default=[10.0, 5.0, 25.0])
    args = ap.parse_args(argv)
    summary = json.loads((args.run_dir / "summary.json").read_text())
    t0 = time.perf_counter()
    robot_models()  # the robot model and its 45 visual geometries, read once per process
    model_s = time.perf_counter() - t0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, fps in enumerate(args.fps):
            out = args.html if (i == 0 and args.html) else Path(tmp) / f"walk_{fps:g}.html"
            t0 = time.perf_counter()
            st = write_html(args.run_dir, out, fps=fps)
            wall = time.perf_counter() - t0
            rows.append({"fps": fps, "frames": st.n_frames, "bytes": st.size, "seconds": wall,
                         "meshes": st.n_meshes, "parts": breakdown(out.read_text())})  # fmt: skip
            print(f"{fps:g} fps: {st.n_frames} frames, {st.size / 1e6:.2f} MB, {wall:.1f} s")
            if i == 0:
                first = out
                shot_s = _shot(first, args.png)
    result = {
        "run": {"scenario": summary.get("scenario"), "duration": summary.get("duration")},
        "html": rows,
        "static_html_meshes_bytes": static_html_meshes(),
        "model_seconds": model_s,
        "screenshot": {
            "png": str(args.png),
            "times": list(SHOT_TIMES),
            "size": SHOT_SIZE,
            "seconds": shot_s,
            "browser": chromium_version(),
        },  # fmt: skip
        "kept_html": str(first) if args.html else None,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.json} and {args.png}")
    return 0


def _shot(html: Path, png: Path) -> float:
    """Screenshots at SHOT_TIMES side by side into ``png``; the seconds it took."""
    import matplotlib.image as mpimg

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        shots = [Shot(Path(tmp) / f"t{t:g}.png", t) for t in SHOT_TIMES]
        imgs = [mpimg.imread(p)[..., :3] for p in screenshots(html, shots, SHOT_SIZE)]
    png.parent.mkdir(parents=True, exist_ok=True)
    gap = np.ones((SHOT_SIZE[1], 8, 3), dtype=imgs[0].dtype)
    mpimg.imsave(png, np.concatenate([imgs[0], gap, imgs[1]], axis=1))
    return time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())

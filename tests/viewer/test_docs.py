"""docs/viewer.md quotes the numbers of docs/data/viewer.json (benchmarks/bench_viewer.py).

The numbers carry ``data`` markers; docs/datarefs.py checks them (as tests/test_docs_numbers.py
does for every page). Here: the viewer page has them for every figure of the data file, and
the screenshot is the one the data file describes.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = json.loads((ROOT / "docs" / "data" / "viewer.json").read_text())
PAGE = ROOT / "docs" / "viewer.md"


def _datarefs():
    spec = importlib.util.spec_from_file_location("datarefs", ROOT / "docs" / "datarefs.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["datarefs"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_page_quotes_the_data_file():
    datarefs = _datarefs()
    assert datarefs.check_page(PAGE, unmarked=True) == []
    text = PAGE.read_text()
    keys = set(datarefs.MARKER.findall(text))
    wanted = [f"html.{i}.{k}" for i in range(len(DATA["html"])) for k in ("fps", "frames", "bytes")]
    wanted += ["html.0.parts.meshcat_js", "static_html_meshes_bytes", "screenshot.seconds"]
    have = {k for _, f, k, _, _ in keys if f == "viewer.json"}
    assert set(wanted) <= have, set(wanted) - have


def test_the_screenshot_is_the_one_described():
    import matplotlib.image as mpimg

    img = mpimg.imread(ROOT / DATA["screenshot"]["png"])
    w, h = DATA["screenshot"]["size"]
    assert img.shape[:2] == (h, 2 * w + 8)  # two shots side by side, 8 px apart
    assert "img/viewer.png" in PAGE.read_text()

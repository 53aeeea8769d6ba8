"""docs/viewer.md quotes the numbers of docs/data/viewer.json (benchmarks/bench_viewer.py)."""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = json.loads((ROOT / "docs" / "data" / "viewer.json").read_text())
PAGE = (ROOT / "docs" / "viewer.md").read_text()


def _mb(n: float, digits: int = 1) -> str:
    return f"{n / 1e6:.{digits}f} MB"


def expected_numbers() -> list[str]:
    """Every number docs/viewer.md quotes, formatted from the data file."""
    out = [f"| {r['fps']:g} | {r['frames']} | {_mb(r['bytes'])} | {r['seconds']:.0f} s |"
           for r in DATA["html"]]  # fmt: skip
    parts = next(r for r in DATA["html"] if r["fps"] == 10)["parts"]
    out += [
        f"JavaScript ({_mb(parts['meshcat_js'], 2)})",
        f"the meshes ({_mb(parts['meshes'], 2)})",
        f"animation ({_mb(parts['animation'], 2)})",
        f"footholds\n({_mb(parts['other_commands'], 2)})",
        f"{_mb(DATA['static_html_meshes_bytes'])} of meshes",
        f"another {DATA['model_seconds']:.1f} s",
        f"took {DATA['screenshot']['seconds']:.0f} s",
        f"each of the {next(r for r in DATA['html'] if r['fps'] == 10)['meshes']} distinct STL",
    ]
    return out


def test_the_page_quotes_the_data_file():
    missing = [s for s in expected_numbers() if s not in PAGE]
    assert not missing, f"docs/viewer.md differs from docs/data/viewer.json: {missing}"


def test_the_screenshot_is_the_one_described():
    import matplotlib.image as mpimg

    img = mpimg.imread(ROOT / DATA["screenshot"]["png"])
    w, h = DATA["screenshot"]["size"]
    assert img.shape[:2] == (h, 2 * w + 8)  # two shots side by side, 8 px apart
    assert "img/viewer.png" in PAGE

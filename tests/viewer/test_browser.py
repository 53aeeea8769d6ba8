"""The HTML renders the robot in a real headless browser (Chromium from Debian's packages).

Three screenshots of one page load: the walk at 0.5 s, at 2.5 s, and at 0.5 s with the robot
hidden (the page's ``centauroShow``); then 0.5 s again. Checked: the images are not blank,
the robot covers pixels the hidden-robot image does not, the two times differ, and the same
time gives the same image (so the difference comes from the time asked for).
"""

from __future__ import annotations

import numpy as np
import pytest
import viewer_run  # the run directory and the fixtures of the viewer tests

from centauro_gait.exceptions import CentauroGaitError
from centauro_gait.viewer.browser import Shot, find_browser, screenshots

html = viewer_run.html
run_dir = viewer_run.run_dir  # html needs it

BROWSER = find_browser()
SIZE = (480, 360)  # px
#: A pixel "differs" when a channel differs by more than this (of 1).
PIXEL_TOL = 0.1


def _read(path) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(path)[..., :3]


def _differing(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of the pixels of a and b that differ."""
    return float((np.abs(a - b).max(axis=-1) > PIXEL_TOL).mean())


needs_browser = pytest.mark.skipif(
    BROWSER is None,
    reason="no headless browser on PATH (chromium, chromium-browser, google-chrome): "
    "apt-get install -y chromium",
)


@needs_browser
def test_html_renders_the_robot_and_changes_with_time(html, tmp_path):
    shots = [
        Shot(tmp_path / "t0.5.png", 0.5),
        Shot(tmp_path / "t2.5.png", 2.5),
        Shot(tmp_path / "t0.5_no_robot.png", 0.5, robot=False),
        Shot(tmp_path / "t0.5_again.png", 0.5),
    ]
    early, late, no_robot, again = (_read(p) for p in screenshots(html.path, shots, SIZE))
    assert early.shape == (SIZE[1], SIZE[0], 3)
    for img in (early, late, no_robot):
        assert img.std() > 0.05  # not blank: the background gradient, the grid, the scene
    robot = _differing(early, no_robot)
    assert robot > 0.01, f"the robot covers {robot:.2%} of the image"
    moved = _differing(early, late)
    assert moved > 0.002, f"0.5 s and 2.5 s differ in {moved:.2%} of the pixels"
    assert _differing(early, again) < 1e-4  # the same time: the same image
    # the robot's pixels are dark (black and bronze parts) against the blue background
    mask = np.abs(early - no_robot).max(axis=-1) > PIXEL_TOL
    assert early[mask].mean() < no_robot[mask].mean()


@needs_browser
def test_a_page_that_fails_is_said(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<html><body><script>throw new Error('no scene here');</script></body></html>")
    with pytest.raises(CentauroGaitError, match="a script failed: Error: no scene here"):
        screenshots(page, [Shot(tmp_path / "x.png", 0.0)], (64, 48))
    assert not (tmp_path / "x.png").exists()

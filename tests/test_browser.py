"""A real browser check: headless Chromium renders the live Meshcat page and the recorded
replay, and the pixels must show the board, the carrots and an image panel."""

import shutil
import subprocess

import cv2
import numpy as np
import pytest
from pydrake.geometry import StartMeshcat

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.scenario import ClosedLoopScenario

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")
W, H = 1400, 900


def screenshot(url, out, profile, virtual_time=True):
    base = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-quic",
        f"--user-data-dir={profile}",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        f"--window-size={W},{H}",
        f"--screenshot={out}",
    ]
    try:
        if not virtual_time:
            raise subprocess.TimeoutExpired(url, 0)
        # Virtual time lets the page finish loading and drawing however slow the machine.
        subprocess.run(base + ["--virtual-time-budget=10000", url], capture_output=True, timeout=20, check=True)
    except subprocess.TimeoutExpired:
        # Software WebGL can starve virtual time: the replay's animation, measured here,
        # finished in 3 s or not in 150 s; a wall-clock cap then (it shot in about 4 s).
        subprocess.run(base + ["--timeout=30000", url], capture_output=True, timeout=150, check=True)
    image = cv2.imread(str(out))
    assert image is not None and image.shape[:2] == (H, W)
    return image[..., ::-1].astype(int)  # RGB


def counts(rgb):
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    carrot = (r > 170) & (g > 60) & (g < 170) & (b < 80)
    board = (r > 200) & (g > 195) & (b > 170) & (r - b > 8) & (r - b < 60)
    # White panel backgrounds render light grey under Meshcat's lights.
    panel_white = (np.minimum(np.minimum(r, g), b) > 215) & (
        np.maximum(np.maximum(r, g), b) - np.minimum(np.minimum(r, g), b) < 10
    )
    return carrot, board, panel_white


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("browser")
    sc = ClosedLoopScenario(model="linear", pushes=2)
    # Live: a loop drawn into a running Meshcat server, the page fetched from it.
    live_meshcat = StartMeshcat()
    run_closed_loop(sc, progress=False, meshcat=live_meshcat)
    live = screenshot(live_meshcat.web_url(), tmp / "live.png", tmp / "profile_live")
    # Replay: a recorded run's self-contained page, opened from disk.
    html = tmp / "replay.html"
    run_closed_loop(sc, progress=False, meshcat=StartMeshcat(), record_html=html)
    # the replay's animation starves virtual time (20 s lost each run): wall clock at once
    replay = screenshot(html.as_uri(), tmp / "replay.png", tmp / "profile_replay", virtual_time=False)
    return {"live": live, "replay": replay}


@pytest.mark.parametrize("page", ["live", "replay"])
def test_board_carrots_and_panels_are_drawn(pages, page):
    rgb = pages[page]
    carrot, board, white = counts(rgb)
    left, right = slice(0, int(0.45 * W)), slice(int(0.45 * W), W)
    # the board and its carrots, left of centre
    assert board[:, left].sum() > 20000, "board not drawn"
    assert carrot[:, left].sum() > 1500, "carrots not drawn"
    # image panels to the right: white backgrounds with orange carrot pixels in them
    assert white[:, right].sum() > 20000, "image panels not drawn"
    panel_orange = (rgb[..., 0] > 200) & (rgb[..., 2] < 170) & (rgb[..., 0] - rgb[..., 2] > 60)
    assert panel_orange[:, right].sum() > 300, "panel images are empty"

"""Set-up shared by all tests: one torch thread, and a synthetic spin recording.

The spin recording has a still background and a dark box that turns on the spot. The
box's width changes with its "heading" as a spinning robot's silhouette does, so the
linear interpolation between its first and last box is wrong in between, and the true box
of every frame is known exactly.
"""

import math
import sys

import numpy as np
import pytest

from camservo.io.recording import Recorder
from camservo.spin.schema import SpinAnnotation, SpinAnnotations
from camservo.types import Box, Frame


@pytest.fixture(scope="session")
def chromium():
    """Debian's chromium under Playwright, one for the session (the page tests share it)."""
    from camservo.gui.browser import CHROMIUM, launch_chromium

    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: `make setup` installs Debian's chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = launch_chromium(p)
        try:
            yield browser
        finally:
            browser.close()


def pytest_runtest_setup(item):
    """One torch thread in the test process, whichever test ran first.

    Ultralytics sets one thread when it trains in a process, so without this a test's
    speed (and its float sums) would depend on the tests before it. On the two shared
    cores one thread is also the fast choice: with two, a training step waits for a core
    that another process holds (a tiny training took 24 s instead of 1 s so).
    """
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


W, H = 160, 120
PLACES = [(40, 40), (120, 80), (40, 90)]
FRAMES_PER_SPIN = 24
GAP = 8


def true_box(place, k):
    cu, cv = place
    half_w = round(3 + 9 * abs(math.cos(2 * math.pi * k / FRAMES_PER_SPIN)))
    return Box(cu - half_w, cv - 8, cu + half_w, cv + 8)


def _floor():
    yy, xx = np.mgrid[0:H, 0:W]
    grey = (120 + 30 * np.sin(xx / 7.0) * np.cos(yy / 5.0)).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


FLOOR = _floor()  # the same in every frame: made once


def render(box, rng):
    image = FLOOR.copy()
    if box is not None:
        image[int(box.v1) : int(box.v2), int(box.u1) : int(box.u2)] = (25, 25, 30)
    noise = rng.normal(0, 2, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


@pytest.fixture
def spin_recording(tmp_path):
    """(recording path, annotations, {frame: true box})."""
    rng = np.random.default_rng(0)
    path = tmp_path / "spins"
    truth, spins, index = {}, [], 0
    with Recorder(path) as rec:
        for place in PLACES:
            for _ in range(GAP):  # driving there: the robot is elsewhere
                rec.write_frame(Frame(render(None, rng), index * 0.1, index))
                index += 1
            first = index
            for k in range(FRAMES_PER_SPIN + 1):
                box = true_box(place, k)
                truth[index] = box
                rec.write_frame(Frame(render(box, rng), index * 0.1, index))
                index += 1
            spins.append(
                SpinAnnotation(
                    first_frame=first,
                    last_frame=index - 1,
                    first_box_xyxy_px=truth[first].xyxy_px,
                    last_box_xyxy_px=truth[index - 1].xyxy_px,
                )
            )
    return path, SpinAnnotations(image_wh=(W, H), spins=spins), truth

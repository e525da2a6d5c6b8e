"""Set-up shared by all tests: one torch thread, and a synthetic spin recording.

The spin recording has a still background and a dark box that turns on the spot. The
box's width changes with its "heading" as a spinning robot's silhouette does, so the
linear interpolation between its first and last box is wrong in between, and the true box
of every frame is known exactly.
"""

import math
import sys

import pytest

from camservo.types import Box
from spinkit import ROBOT_BGR, record_spins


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


@pytest.fixture
def make_sim():
    """Build simulations that are closed after the test, 160x120 at 10 fps by default."""
    from camservo.sim.config import CameraConfig, SimConfig
    from camservo.sim.world import Simulation

    sims = []

    def make(**kwargs):
        kwargs.setdefault("camera", CameraConfig(width_px=160, height_px=120, fps=10))
        sim = Simulation(SimConfig(**kwargs))
        sims.append(sim)
        return sim

    yield make
    for sim in sims:
        sim.close()


# The files whose module fixtures run for minutes (the end-to-end demo, every benchmark on
# its tiny profile): first, so that two of make test's workers start them at once and
# the other tests fill the third beside them.
LONG_FILES = ("test_end_to_end.py", "test_harness.py")


def pytest_collection_modifyitems(items):
    def rank(item) -> int:
        name = item.path.name
        return LONG_FILES.index(name) if name in LONG_FILES else len(LONG_FILES)

    items.sort(key=rank)  # stable: the order within each rank is the collected one


_fuzz_tests: dict[str, dict] = {}  # the xdist workers' fuzz entries (tests/fuzz/conftest.py)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    _fuzz_tests.update(getattr(node, "workeroutput", {}).get("camservo_fuzz", {}))


def pytest_terminal_summary(terminalreporter):
    if _fuzz_tests:
        from fuzz import kit

        kit.report(terminalreporter, kit.totals(_fuzz_tests))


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


PLACES = [(40, 40), (120, 80), (40, 90)]
FRAMES_PER_SPIN = 24


def true_box(place, k):
    cu, cv = place
    half_w = round(3 + 9 * abs(math.cos(2 * math.pi * k / FRAMES_PER_SPIN)))
    return Box(cu - half_w, cv - 8, cu + half_w, cv + 8)


@pytest.fixture
def spin_recording(tmp_path):
    """(recording path, annotations, {frame: true box})."""

    def draw(image, place, k):
        box = true_box(place, k)
        image[int(box.v1) : int(box.v2), int(box.u1) : int(box.u2)] = ROBOT_BGR
        return box

    annotations, truth = record_spins(tmp_path / "spins", PLACES, FRAMES_PER_SPIN, draw, seed=0)
    return tmp_path / "spins", annotations, truth

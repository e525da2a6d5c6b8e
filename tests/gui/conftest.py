"""Fixtures of the GUI tests: a tiny deployment, a session on fake devices, a browser.

The browser is Debian's chromium driven by Playwright (its own browser download does
not work here); `make setup` installs it. Screenshots go to test-artifacts/gui/.
"""

import pytest
from fastapi.testclient import TestClient

from camservo.gui.server import ServerThread, open_session
from gui.kit import LOCAL, FakeCamera, FakeRobot, StillPerception, wait_for
from gui.truth import ServedTruthLook, SimTruth, TruthPerception


@pytest.fixture
def deployment(tmp_path):
    root = tmp_path / "deploy"
    root.mkdir()
    # StillPerception sees the robot standing whatever it is told: no stall check.
    (root / "deployment.yaml").write_text(
        "gui: {deadman_s: 0.3, control_idle_s: 30}\nsafety: {stall_box_widths: 0}\n"
    )
    return root


@pytest.fixture
def fake_session(deployment):
    """A session on fake devices; yields (session, camera, robot); closed afterwards."""
    camera, robot = FakeCamera(), FakeRobot()
    holder = {"perception": StillPerception()}
    session = open_session(
        deployment, devices=(camera, robot), perception=lambda d: holder["perception"]
    )
    session.holder = holder
    try:
        wait_for(lambda: session.hub.image_wh is not None, 5.0)
        yield session, camera, robot
    finally:
        session.close()


@pytest.fixture
def client(fake_session):
    with TestClient(fake_session[0].app, base_url=LOCAL) as c:
        yield c


@pytest.fixture
def page(chromium):
    """A fresh browser context (its own profile, cookies and storage) and page."""
    context = chromium.new_context(viewport={"width": 1280, "height": 760})
    try:
        pg = context.new_page()
        pg.errors = []
        pg.on("pageerror", lambda e: pg.errors.append(str(e)))
        yield pg
    finally:
        context.close()


@pytest.fixture
def served(fake_session):
    """The fake session's app on a real port; yields (base URL, session, robot)."""
    session, _, robot = fake_session
    server = ServerThread(session.app)
    try:
        yield server.url, session, robot
    finally:
        server.close()


def _sim_gui(deployment, sim_yaml, **session_kw):
    """The GUI in sim mode on sim_yaml: it starts `camservo sim serve` itself; yields
    (URL, session, truth): the truth serves the test and the perfect eye of the steps."""
    (deployment / "deployment.yaml").write_text(sim_yaml)
    holder = {}
    session = open_session(
        deployment,
        perception=lambda d: TruthPerception(holder["truth"]),
        look=lambda d: ServedTruthLook(holder["truth"]),
        **session_kw,
    )
    truth = holder["truth"] = SimTruth(session.devices.service.zenoh_endpoint)
    server = ServerThread(session.app)
    try:
        assert wait_for(lambda: truth.latest() is not None and session.hub.image_wh, 60)
        yield server.url, session, truth
    finally:
        server.close()
        truth.close()
        session.close()
    assert session.devices.service.proc.poll() is not None  # the simulator ended with the session


@pytest.fixture
def sim_session(deployment):
    yield from _sim_gui(
        deployment,
        "sim: {room: empty_room, actors: false, lighting_drift: false, seed: 3,\n"
        "      camera: {width_px: 320, height_px: 240, fps: 10}}\n",
    )


@pytest.fixture
def fleet_sim_session(deployment):
    """Two robots of the same model in office_1, facing apart."""
    yield from _sim_gui(
        deployment,
        "sim: {room: office_1, actors: false, lighting_drift: false, seed: 3,\n"
        "      camera: {width_px: 320, height_px: 240, fps: 10},\n"
        "      start_xy_m: [2.6, 3.0], start_yaw_deg: 0,\n"
        "      others: [{name: robot2, start_xy_m: [3.6, 4.6], start_yaw_deg: -90}]}\n",
    )

"""Several robots on the page: the list, a path per robot, STOP to every link, and the
fleet step on fake robots that move as they are told (gui.kit.FakeFleet)."""

import json
import math
import time

import pytest
from fastapi.testclient import TestClient

from camservo.gui.server import open_session
from camservo.io.recording import Recording
from camservo.types import STOP
from gui.kit import LOCAL, FakeCamera, FakeFleet, wait_for

A = {"X-Camservo-Client": "client-a"}
ROBOTS = (
    "devices:\n  kind: real\n  camera: {source: '0'}\n  robots:\n"
    "    - {name: robot1, model: bot, key: robot1/cmd_vel}\n"
    "    - {name: robot2, model: bot, key: robot2/cmd_vel}\n"
)
# Each robot faces along its path (phi counter-clockwise from +u, v down).
START = {"robot1": (30.0, 30.0, 0.0), "robot2": (130.0, 90.0, math.pi)}
PATHS = {"robot1": [[30, 30], [90, 30]], "robot2": [[130, 90], [70, 90]]}


@pytest.fixture
def fleet(deployment):
    """A session with two robots; yields (client, session, FakeFleet)."""
    cfg = deployment / "deployment.yaml"
    cfg.write_text(cfg.read_text() + ROBOTS)
    fake = FakeFleet(START)
    links = dict(fake.links)
    first = links.pop("robot1")
    session = open_session(
        deployment, devices=(FakeCamera(), first, links), look=lambda d: fake.look
    )
    try:
        assert wait_for(lambda: session.hub.image_wh is not None, 5.0)
        with TestClient(session.app, base_url=LOCAL) as client:
            yield client, session, fake
    finally:
        session.close()


def test_the_page_lists_every_robot_with_its_model_key_and_path(fleet):
    client, _, _ = fleet
    robots = client.get("/api/robots").json()["robots"]
    assert [(r["name"], r["model"], r["key"], r["path"]) for r in robots] == [
        ("robot1", "bot", "robot1/cmd_vel", None),
        ("robot2", "bot", "robot2/cmd_vel", None),
    ]
    assert [r["name"] for r in client.get("/api/state").json()["robots"]] == ["robot1", "robot2"]


def test_a_path_per_robot_is_checked_then_saved_and_removed(fleet, deployment):
    client, _, _ = fleet
    file = deployment / "follow" / "paths" / "robot2.json"
    r = client.put("/api/robots/robot2/path", json={"corners_px": [[30, 60], [400, 60]]})
    assert r.status_code == 422 and r.json()["error"].startswith("path of robot2")
    assert "\n" not in r.json()["error"] and not file.exists()
    r = client.put("/api/robots/robot9/path", json={"corners_px": PATHS["robot2"]})
    assert r.status_code == 404 and "no robot 'robot9'" in r.json()["error"]
    assert client.put("/api/robots/robot2/path", json={"corners_px": PATHS["robot2"]}).is_success
    assert json.loads(file.read_text())["corners_px"] == PATHS["robot2"]
    listed = {r["name"]: r["path"] for r in client.get("/api/robots").json()["robots"]}
    assert listed["robot1"] is None and listed["robot2"]["corners_px"] == PATHS["robot2"]
    assert not (deployment / "follow" / "path.json").exists()  # the one-robot path
    assert client.delete("/api/robots/robot2/path").json() == {"path": None}
    assert not file.exists()


def test_stop_reaches_every_robot_link(fleet):
    client, _, fake = fleet
    assert client.post("/api/stop").json() == {"stopped": True}
    assert all(link.last() == STOP for link in fake.links.values())


def test_the_fleet_step_without_any_path_fails_in_one_line(fleet):
    client, session, _ = fleet
    assert client.post("/api/steps/follow_fleet", json={}, headers=A).is_success
    assert wait_for(lambda: session.runner.current.state != "running", 10.0)
    run = session.runner.current
    assert run.state == "failed" and run.message.startswith("follow_fleet: no robot has a path")


def _views(client):
    return {r["name"]: r for r in client.get("/api/state").json()["robots"]}


@pytest.mark.slow
def test_the_fleet_step_tells_the_robots_apart_and_brings_each_to_its_last_corner(
    fleet, deployment
):
    client, session, fake = fleet
    for name, corners in PATHS.items():
        assert client.put(f"/api/robots/{name}/path", json={"corners_px": corners}).is_success
    assert client.post("/api/steps/follow_fleet", json={"max_seconds": 60}, headers=A).is_success
    # Identified: each robot's view carries its own track while it drives.
    assert wait_for(lambda: all(v.get("state") == "driving" for v in _views(client).values()), 20.0)
    assert {n: v["track"] for n, v in _views(client).items()} == fake.track_of
    assert wait_for(lambda: session.runner.current.state != "running", 40.0)
    run = session.runner.current
    assert run.state == "done", run.message
    assert run.result["completed"] and sorted(run.result["completed_robots"]) == list(PATHS)
    for name, corners in PATHS.items():
        assert math.dist(fake.poses[name][:2], corners[-1]) < 8.0
        assert fake.links[name].last() == STOP
    assert all(v["state"] == "done" for v in _views(client).values())
    with Recording(deployment / "follow" / "recording") as rec:  # the run, recorded
        assert len(rec) == run.result["frames"]
        for name in PATHS:
            commands = [tw for _, tw in rec.commands(name)]
            assert len(commands) == len(rec) and commands[-1] == STOP
            assert max(tw.v_mps for tw in commands) > 0.05


def test_stop_ends_the_fleet_step_and_every_robot_gets_zero(fleet):
    client, session, fake = fleet
    for name, corners in PATHS.items():
        client.put(f"/api/robots/{name}/path", json={"corners_px": corners})
    assert client.post("/api/steps/follow_fleet", json={}, headers=A).is_success
    assert wait_for(lambda: any(v.get("state") == "driving" for v in _views(client).values()), 20.0)
    client.post("/api/stop")
    t_answered = time.monotonic()
    assert all(link.last() == STOP for link in fake.links.values())
    assert wait_for(lambda: session.runner.current.state != "running", 15.0)
    assert session.runner.current.state == "stopped"
    for link in fake.links.values():
        with link.lock:
            assert [t for t, tw in link.sent if t > t_answered and not tw.is_zero] == []

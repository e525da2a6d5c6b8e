"""The GUI's HTTP API on fake devices: validation, the token rule, control, stop, dead-man."""

import json
import time

import pytest
from fastapi.testclient import TestClient

from camservo.gui.server import open_session, resolve_token
from camservo.types import STOP, Twist
from gui.kit import LOCAL, SPIN, H, W, wait_for, write_spin_recording, write_wanted_box_labels

A = {"X-Camservo-Client": "client-a"}
B = {"X-Camservo-Client": "client-b"}
SQUARE = [[20, 20], [140, 20], [140, 100], [20, 100]]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({}, "polygon_px must be a list"),
        ([1, 2], "must be a JSON object"),
        ({"polygon_px": [[20, 20], [140, 20]]}, "at least 3 points"),
        ({"polygon_px": [[20, 20], [140, 100], [140, 20], [20, 100]]}, "crosses itself"),
        ({"polygon_px": [[20, 20], [200, 20], [140, 100]]}, "outside the 160x120 image"),
        ({"polygon_px": [["a", 2], [3, 4], [5, 6]]}, "polygon_px.0.0"),
        ({"polygon_px": [[i % 150, i % 110] for i in range(201)]}, "at most 200"),
        ({"polygon_px": SQUARE, "image_wh": [640, 480]}, "drawn on a 640x480 picture"),
        ({"polygon_px": SQUARE, "colour": "red"}, "colour: Extra inputs"),
    ],
)
def test_a_bad_geofence_is_refused_in_one_line(client, deployment, body, message):
    r = client.put("/api/geofence", json=body)
    assert r.status_code == 422
    error = r.json()["error"]
    assert message in error and "\n" not in error and error.startswith("geofence")
    assert not (deployment / "wander" / "geofence.json").exists()


def test_nan_and_broken_json_are_refused(client):
    nan = '{"polygon_px": [[NaN, 1], [3, 4], [5, 9]]}'
    r = client.put("/api/geofence", content=nan, headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "not a finite number" in r.json()["error"]
    r = client.put("/api/path", content="{corners", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "not valid JSON" in r.json()["error"]


def test_geometry_saves_on_the_cameras_picture_and_loads_back(client, deployment):
    assert client.get("/api/geofence").json() == {"geofence": None}
    assert client.put("/api/geofence", json={"polygon_px": SQUARE}).status_code == 200
    saved = json.loads((deployment / "wander" / "geofence.json").read_text())
    assert saved["image_wh"] == [W, H] and saved["polygon_px"] == SQUARE
    assert client.get("/api/geofence").json()["geofence"]["polygon_px"] == SQUARE
    r = client.put("/api/path", json={"corners_px": [[30, 60]]})
    assert r.status_code == 422 and "at least 2 points" in r.json()["error"]
    assert client.put("/api/path", json={"corners_px": [[30, 60], [130, 60]]}).status_code == 200
    assert json.loads((deployment / "follow" / "path.json").read_text())["image_wh"] == [W, H]


def test_token_rule(deployment, fake_session):
    session = fake_session[0]
    assert resolve_token("127.0.0.1", None) is None
    assert resolve_token("::1", None) is None
    assert len(resolve_token("0.0.0.0", None)) > 20  # made, printed once by run_gui
    assert resolve_token("0.0.0.0", "given") == "given"
    from camservo.gui.app import create_app

    app = create_app(session.hub, session.runner, session.deploy, token="s3cret")
    with TestClient(app) as c:
        for url in ("/", "/api/state", "/static/app.js", "/api/geofence", "/api/spins"):
            assert c.get(url).status_code == 401, url
        assert c.post("/api/stop").status_code == 401
        assert c.get("/api/state", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert c.get("/api/state", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert c.get("/api/state?token=s3cret").status_code == 200
        page = c.get("/?token=s3cret")  # the page sets a cookie for its assets
        assert page.status_code == 200 and "camservo_token" in page.headers["set-cookie"]
        assert c.get("/static/app.js").status_code == 200
        c.cookies.clear()
        assert c.get("/static/app.js").status_code == 401


def test_other_origins_and_big_bodies_are_refused(client):
    r = client.post("/api/stop", headers={"Origin": "http://elsewhere.example"})
    assert r.status_code == 403
    r = client.put("/api/path", content=b"x" * (2 << 20))
    assert r.status_code == 413


def test_control_lock_and_stop(client, fake_session):
    robot = fake_session[2]
    r = client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0.0}, headers=A)
    assert r.status_code == 200
    r = client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0.0}, headers=B)
    assert r.status_code == 409 and "another client" in r.json()["error"]
    assert client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0}).status_code == 409
    assert client.get("/api/state", headers=B).json()["control"] == "other"
    assert client.post("/api/steps/follow", json={}, headers=B).status_code == 409
    assert client.post("/api/stop", headers=B).status_code == 200  # anyone may stop
    assert robot.last() == STOP
    assert client.post("/api/control/release", headers=A).json() == {"released": True}
    r = client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0.0}, headers=B)
    assert r.status_code == 200


def test_teleop_is_clipped_and_stops_without_refresh(client, fake_session):
    session, _, robot = fake_session
    r = client.post("/api/teleop", json={"v_mps": 5.0, "omega_radps": -9.0}, headers=A)
    assert r.json()["sent"] == {"v_mps": 0.3, "omega_radps": -1.0}  # GuiConfig's limits
    t_sent = time.monotonic()
    assert wait_for(lambda: robot.last() == STOP, 2.0)
    stopped_after_s = time.monotonic() - t_sent
    assert 0.25 < stopped_after_s < 0.3 + 0.2  # the dead-man, deadman_s = 0.3
    assert session.hub.deadman_stops == 1
    r = client.post("/api/teleop", json={"v_mps": "fast", "omega_radps": 0}, headers=A)
    assert r.status_code == 422 and "v_mps" in r.json()["error"]


def test_stop_ends_a_running_follow_and_zero_goes_out_at_once(client, fake_session, deployment):
    session, _, robot = fake_session
    client.put("/api/path", json={"corners_px": [[30, 60], [150, 60]]})
    r = client.post("/api/steps/follow", json={"max_seconds": 30}, headers=A)
    assert r.status_code == 200, r.text
    assert wait_for(lambda: (robot.last() or STOP).v_mps > 0.05, 5.0)  # it drives
    r = client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0}, headers=A)
    assert r.status_code == 409 and "step is driving" in r.json()["error"]
    assert client.get("/api/state").json()["mode"] in ("align", "follow")
    client.post("/api/stop")
    # The loop may send once more while the request is on its way; once it has been
    # answered, zero has gone out and nothing else may.
    t_answered = time.monotonic()
    assert robot.last() == STOP
    # The step then writes its plot and ends; a starved machine takes seconds for that.
    assert wait_for(lambda: session.runner.current.state != "running", 15.0)
    with robot.lock:
        after = [t for t, tw in robot.sent if t > t_answered and not tw.is_zero]
    assert after == []
    status = client.get("/api/steps").json()["finished"]["follow"]
    assert status["state"] == "stopped" and status["result"]["frames"] >= 1
    assert status["plots"] == ["gui/follow.png"] and (deployment / "gui" / "follow.png").exists()
    assert client.get("/api/files/gui/follow.png").status_code == 200
    assert client.get("/api/files/../deployment.yaml").status_code == 404
    assert client.post("/api/teleop", json={"v_mps": 0.1, "omega_radps": 0}, headers=A).is_success


def test_a_step_that_cannot_start_says_why(client):
    r = client.post("/api/steps/wander", json={}, headers=A)
    assert r.status_code == 200
    assert wait_for(lambda: client.get("/api/steps").json()["current"]["state"] == "failed", 5)
    message = client.get("/api/steps").json()["current"]["message"]
    assert "geofence.json" in message and "does not exist" in message
    r = client.post("/api/steps/wander", json={"minutes": -1}, headers=A)
    assert r.status_code == 422 and "minutes" in r.json()["error"]
    assert client.post("/api/steps/fly", json={}, headers=A).status_code == 422


def test_spin_annotations_api(client, deployment):
    assert client.get("/api/spins").status_code == 422  # no recording yet
    write_spin_recording(deployment)
    listing = client.get("/api/spins").json()
    assert listing["image_wh"] == [W, H] and len(listing["spins"]) == 1
    assert client.get(f"/api/spins/frame/{SPIN[0]}.jpg").content[:2] == b"\xff\xd8"
    assert client.get("/api/spins/frame/99.jpg").status_code == 422
    spin = {"first_frame": SPIN[0], "last_frame": SPIN[1]}
    r = client.put("/api/spins/annotations", json={"spins": [spin]})
    assert r.status_code == 422 and "no spin has both boxes" in r.json()["error"]
    bad = {**spin, "first_box_xyxy_px": [10, 10, 200, 50], "last_box_xyxy_px": [10, 10, 30, 30]}
    r = client.put("/api/spins/annotations", json={"spins": [bad]})
    assert r.status_code == 422 and "outside the 160x120 image" in r.json()["error"]
    wrong = {**bad, "first_frame": 4, "first_box_xyxy_px": [10, 10, 30, 30]}
    r = client.put("/api/spins/annotations", json={"spins": [wrong]})
    assert r.status_code == 422 and "not a recorded spin" in r.json()["error"]
    good = {**spin, "first_box_xyxy_px": [10, 10, 30, 30], "last_box_xyxy_px": [40, 20, 60, 40]}
    assert client.put("/api/spins/annotations", json={"spins": [good]}).status_code == 200
    saved = json.loads((deployment / "spin" / "annotations.json").read_text())
    assert saved["schema"] == "camservo.spin_annotations"
    assert saved["spins"] == [{**good, "more_boxes": []}]
    boxes = client.post("/api/spins/boxes", json=good).json()
    assert boxes["linear"][str(SPIN[0])] == [10, 10, 30, 30]
    middle = (SPIN[0] + SPIN[1]) / 2
    assert boxes["linear"][str(int(middle))] == pytest.approx([24, 14.67, 44, 34.67], abs=0.01)
    assert client.get("/api/spins").json()["spins"][0]["last_box_xyxy_px"] == [40, 20, 60, 40]


def test_a_save_from_the_page_keeps_the_boxes_drawn_inside_a_spin(client, deployment):
    write_spin_recording(deployment)
    more = [{"frame": SPIN[0] + 3, "box_xyxy_px": [12, 12, 32, 32]}]
    spin = {"first_frame": SPIN[0], "last_frame": SPIN[1], "first_box_xyxy_px": [10, 10, 30, 30]}
    drawn = {**spin, "last_box_xyxy_px": [40, 20, 60, 40], "more_boxes": more}
    assert client.put("/api/spins/annotations", json={"spins": [drawn]}).status_code == 200
    # The page sends only the first and last boxes: the one inside the spin stays.
    moved = {**spin, "last_box_xyxy_px": [41, 20, 61, 40]}
    assert client.put("/api/spins/annotations", json={"spins": [moved]}).status_code == 200
    saved = json.loads((deployment / "spin" / "annotations.json").read_text())
    assert saved["spins"] == [{**moved, "more_boxes": more}]


def test_the_listing_names_the_frame_the_label_step_wants_a_box_on(client, deployment):
    write_spin_recording(deployment)
    spin = {"first_frame": SPIN[0], "last_frame": SPIN[1], "first_box_xyxy_px": [10, 10, 30, 30]}
    spin["last_box_xyxy_px"] = [40, 20, 60, 40]
    assert client.put("/api/spins/annotations", json={"spins": [spin]}).status_code == 200
    assert client.get("/api/spins").json()["spins"][0]["wanted_frame"] is None  # no labels
    asked = SPIN[0] + 4
    write_wanted_box_labels(deployment, asked)
    assert client.get("/api/spins").json()["spins"][0]["wanted_frame"] == asked
    # Drawn there, it is asked for no more, before the spins are labelled again.
    drawn = {**spin, "more_boxes": [{"frame": asked, "box_xyxy_px": [20, 12, 40, 32]}]}
    assert client.put("/api/spins/annotations", json={"spins": [drawn]}).status_code == 200
    assert client.get("/api/spins").json()["spins"][0]["wanted_frame"] is None
    # A damaged labels file costs the ask, not the panel.
    (deployment / "spin" / "labels.json").write_text("{not json")
    listing = client.get("/api/spins").json()
    assert listing["spins"][0]["wanted_frame"] is None and "labels" in listing["note"]


@pytest.mark.slow
def test_label_spins_runs_as_a_child_process_with_its_results(client, deployment):
    write_spin_recording(deployment)
    good = {
        "first_frame": SPIN[0],
        "last_frame": SPIN[1],
        "first_box_xyxy_px": [70, 48, 90, 72],
        "last_box_xyxy_px": [70, 48, 90, 72],
    }
    client.put("/api/spins/annotations", json={"spins": [good]})
    assert client.post("/api/steps/label_spins", json={}, headers=A).status_code == 200
    done = wait_for(lambda: client.get("/api/steps").json()["current"]["state"] != "running", 60)
    run = client.get("/api/steps").json()["current"]
    assert done and run["state"] == "done", run
    assert run["progress"] == 1.0 and "labelled 16 frames" in run["message"]
    assert run["result"]["schema"] == "camservo.rotation"
    assert (deployment / "spin" / "labels.json").exists()


def test_closing_the_session_stops_the_robot_and_releases_the_devices(deployment):
    from gui.kit import FakeCamera, FakeRobot

    camera, robot = FakeCamera(), FakeRobot()
    session = open_session(deployment, devices=(camera, robot))
    wait_for(lambda: session.hub.image_wh is not None, 5.0)
    with TestClient(session.app, base_url=LOCAL) as c:
        c.post("/api/teleop", json={"v_mps": 0.2, "omega_radps": 0.0}, headers=A)
    assert robot.last() == Twist(0.2, 0.0)
    session.close()
    assert robot.last() == STOP and robot.closed and camera.closed

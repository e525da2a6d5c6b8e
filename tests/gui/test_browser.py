"""The page in a real browser (Debian's chromium, headless, through Playwright).

Fake devices for the token rule, the drawing editor and the spin annotation; the
simulator as a service (`camservo sim serve`, started by the GUI itself) for following a
path drawn with the mouse and stopping it with Escape.
"""

import json
import math
import time

import pytest

from camservo.gui.app import create_app
from camservo.gui.server import ServerThread
from gui.kit import (
    SPIN,
    H,
    W,
    click_at,
    drag,
    open_tab,
    screenshot,
    to_screen,
    wait_for,
    write_spin_recording,
    write_wanted_box_labels,
)

SAVED = "#message.ok"


def test_token_rule_in_the_browser(fake_session, page):
    session = fake_session[0]
    server = ServerThread(create_app(session.hub, session.runner, session.deploy, "s3cret"))
    try:
        refused = page.goto(server.url + "/")
        assert refused.status == 401 and "needs its token" in page.content()
        screenshot(page, "token_refused")
        page.goto(server.url + "/?token=s3cret")
        assert page.evaluate("location.search") == ""  # the token leaves the address bar
        page.wait_for_function("window.camservoView.frames >= 5", timeout=10000)
        page.wait_for_function("document.getElementById('stats').textContent.includes('fps')")
        codes = page.evaluate(
            """async () => {
              const get = async (url, token) => (await fetch(url, {credentials: "omit",
                headers: token ? {Authorization: "Bearer " + token} : {}})).status;
              return [await get("/api/state", null), await get("/api/state", "wrong"),
                      await get("/api/state", "s3cret"), await get("/api/stream.mjpg", null),
                      await get("/api/stream.mjpg?token=wrong", null)];
            }"""
        )
        assert codes == [401, 401, 200, 401, 401]
        screenshot(page, "token_accepted")
        assert page.errors == []
    finally:
        server.close()


def test_drawing_edits_refuses_a_crossing_polygon_and_saves(served, page, deployment):
    url, _, _ = served
    page.goto(url + "/")
    page.wait_for_function("window.camservoView.frames >= 2")
    page.click('.tabs button[data-tab="draw"]')
    page.click("#draw-edit")
    bow_tie = [(20, 20), (140, 100), (140, 20), (20, 100)]
    click_at(page, "#overlay", (W, H), bow_tie)
    assert page.locator("#overlay circle.handle").count() == 4
    page.click("#draw-save")
    page.wait_for_selector("#message.error")
    assert "crosses itself" in page.text_content("#message")
    assert not (deployment / "wander" / "geofence.json").exists()
    # Drag the second point to the bottom-left's place and back out: a simple square.
    drag(page, "#overlay", (W, H), (140, 100), (140, 20))
    drag(page, "#overlay", (W, H), (140, 20), (140, 100))  # the handle on top: the third
    page.locator("#overlay circle.handle").nth(1).click(button="right")  # delete point 1
    assert page.locator("#overlay circle.handle").count() == 3
    click_at(page, "#overlay", (W, H), [(20, 100)])
    screenshot(page, "draw_editing")
    page.click("#draw-save")
    page.wait_for_selector(SAVED)
    fence = json.loads((deployment / "wander" / "geofence.json").read_text())
    assert fence["image_wh"] == [W, H]
    expected = [(20, 20), (140, 100), (20, 100)]
    assert len(fence["polygon_px"]) == 3
    for got, want in zip(fence["polygon_px"], expected, strict=True):
        assert math.dist(got, want) < 1.0
    assert page.errors == []


def load_spins(page, url):
    """The page's Spins panel with the recording's spins loaded and both frames shown."""
    page.goto(url + "/")
    page.click('.tabs button[data-tab="spins"]')
    page.click("#spins-load")
    page.wait_for_function(
        "['#spin-first img', '#spin-last img'].every(s => document.querySelector(s).naturalWidth)"
    )


def test_annotating_a_spin_writes_the_annotations_file(served, page, deployment):
    write_spin_recording(deployment)
    url, _, _ = served
    load_spins(page, url)
    first, last = "#spin-first svg", "#spin-last svg"
    drag(page, first, (W, H), (60, 45), (100, 75))  # draw the first box
    drag(page, last, (W, H), (50, 40), (90, 70))  # draw the last box,
    drag(page, last, (W, H), (70, 55), (80, 60))  # move it by (10, 5),
    drag(page, last, (W, H), (100, 75), (104, 79))  # and resize it by its corner
    page.click("#spins-save")
    page.wait_for_selector(SAVED)
    saved = json.loads((deployment / "spin" / "annotations.json").read_text())
    assert saved["schema"] == "camservo.spin_annotations" and saved["image_wh"] == [W, H]
    (spin,) = saved["spins"]
    assert (spin["first_frame"], spin["last_frame"]) == SPIN
    assert spin["first_box_xyxy_px"] == pytest.approx([60, 45, 100, 75], abs=0.8)
    assert spin["last_box_xyxy_px"] == pytest.approx([60, 45, 104, 79], abs=0.8)
    # The scrubber shows the interpolated box of a frame in between.
    middle = 12
    page.eval_on_selector(
        "#scrubber", "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", middle
    )
    page.wait_for_function(
        f"document.getElementById('scrub-info').textContent.includes('frame {middle}')"
    )
    rect = page.locator('#spin-scrub svg rect[data-kind="linear"]')
    t = (middle - SPIN[0]) / (SPIN[1] - SPIN[0])
    a, b = spin["first_box_xyxy_px"], spin["last_box_xyxy_px"]
    assert float(rect.get_attribute("width")) == pytest.approx(
        (a[2] - a[0]) + t * ((b[2] - b[0]) - (a[2] - a[0])), abs=0.01
    )
    screenshot(page, "spin_annotation")
    assert page.errors == []


def scrub_to(page, frame):
    page.eval_on_selector(
        "#scrubber", "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", frame
    )
    page.wait_for_function(
        f"document.getElementById('scrub-info').textContent.startsWith('frame {frame} ')"
    )


@pytest.mark.slow
def test_one_more_box_drawn_on_a_middle_frame_is_saved_and_bends_the_interpolation(
    served, page, deployment
):
    """The box the label step asks for, drawn on the scrubbed frame of a spin."""
    write_spin_recording(deployment)
    url, _, _ = served
    load_spins(page, url)
    drag(page, "#spin-first svg", (W, H), (60, 45), (100, 75))
    drag(page, "#spin-last svg", (W, H), (60, 45), (100, 75))
    middle = (SPIN[0] + SPIN[1]) // 2
    scrub_to(page, middle)
    assert "draw one more box" in page.text_content("#scrub-info")
    drag(page, "#spin-scrub svg", (W, H), (20, 30), (70, 90))  # not where the line runs
    page.wait_for_selector('#spin-scrub svg rect[data-kind="drawn"]')
    page.wait_for_function(
        "document.getElementById('scrub-info').textContent.includes('drawn [20, 30, 70, 90]')"
    )
    # The line between the drawn boxes now passes through the middle one.
    rect = page.locator('#spin-scrub svg rect[data-kind="linear"]')
    assert float(rect.get_attribute("x")) == pytest.approx(20, abs=0.8)
    assert float(rect.get_attribute("width")) == pytest.approx(50, abs=0.8)
    page.click("#spins-save")
    page.wait_for_selector(SAVED)
    (spin,) = json.loads((deployment / "spin" / "annotations.json").read_text())["spins"]
    (more,) = spin["more_boxes"]
    assert more["frame"] == middle
    assert more["box_xyxy_px"] == pytest.approx([20, 30, 70, 90], abs=0.8)
    # Loaded again, the page shows it; a right-click removes it.
    load_spins(page, url)
    scrub_to(page, middle)
    page.wait_for_selector('#spin-scrub svg rect[data-kind="drawn"]')
    page.mouse.click(*to_screen(page, "#spin-scrub svg", 40, 60, (W, H)), button="right")
    page.wait_for_selector('#spin-scrub svg rect[data-kind="drawn"]', state="detached")
    page.click("#spins-save")
    page.wait_for_selector(SAVED)
    (spin,) = json.loads((deployment / "spin" / "annotations.json").read_text())["spins"]
    assert spin["more_boxes"] == []
    screenshot(page, "spin_more_box")
    assert page.errors == []


def test_the_spins_panel_opens_on_the_frame_the_label_step_wants_a_box_on(served, page, deployment):
    write_spin_recording(deployment)
    url, _, _ = served
    asked = SPIN[0] + 6
    spin = {"first_frame": SPIN[0], "last_frame": SPIN[1], "more_boxes": []}
    spin["first_box_xyxy_px"] = spin["last_box_xyxy_px"] = [60, 45, 100, 75]
    annotations = {"schema": "camservo.spin_annotations", "image_wh": [W, H], "spins": [spin]}
    (deployment / "spin" / "annotations.json").write_text(json.dumps(annotations))
    write_wanted_box_labels(deployment, asked)
    load_spins(page, url)
    page.wait_for_function(
        "document.getElementById('scrub-info').textContent.includes('asks for one more box')"
    )
    assert page.input_value("#scrubber") == str(asked)
    assert f"wanted on frame {asked}" in page.text_content("#spin-select")
    drag(page, "#spin-scrub svg", (W, H), (62, 47), (98, 73))
    page.click("#spins-save")
    page.wait_for_selector(SAVED)
    (saved,) = json.loads((deployment / "spin" / "annotations.json").read_text())["spins"]
    assert [m["frame"] for m in saved["more_boxes"]] == [asked]
    assert page.errors == []


def _path_from(d, wh, length_px=70.0, margin_px=20.0):
    """From the robot's image point, along its heading if that stays in view, else turned."""
    u0, v0 = (
        (d["box_xyxy_px"][0] + d["box_xyxy_px"][2]) / 2,
        (d["box_xyxy_px"][1] + d["box_xyxy_px"][3]) / 2,
    )
    inside = lambda p: margin_px < p[0] < wh[0] - margin_px and margin_px < p[1] < wh[1] - margin_px  # noqa: E731
    for turn in (0.0, math.pi / 2, -math.pi / 2, math.pi):
        a = d["phi_image_rad"] + turn
        p1 = (u0 + length_px * math.cos(a), v0 - length_px * math.sin(a))
        p2 = (
            p1[0] + 0.6 * length_px * math.cos(a + math.pi / 2),
            p1[1] - 0.6 * length_px * math.sin(a + math.pi / 2),
        )
        if inside(p1) and inside(p2):
            return [(u0, v0), p1, p2]
    raise AssertionError(f"no path fits in view from {(u0, v0)}")


@pytest.mark.slow
def test_follow_a_path_drawn_with_the_mouse_and_escape_stops_it(sim_session, page, deployment):
    url, session, truth = sim_session
    wh = session.hub.image_wh
    open_tab(page, url, "draw")
    page.click("#draw-edit")
    fence = [(10, 10), (wh[0] - 10, 10), (wh[0] - 10, wh[1] - 10), (10, wh[1] - 10)]
    click_at(page, "#overlay", wh, fence)
    page.click("#draw-save")
    page.wait_for_selector(SAVED)
    path = _path_from(truth.latest(), wh)
    page.check('input[name="shape"][value="path"]')
    page.click("#draw-edit")
    click_at(page, "#overlay", wh, path)
    page.click("#draw-save")
    page.wait_for_function(
        "document.getElementById('message').textContent.includes('saved the path')"
    )
    page.click("#draw-done")
    assert json.loads((deployment / "wander" / "geofence.json").read_text())["image_wh"] == list(wh)
    page.click('.tabs button[data-tab="run"]')
    page.click('button[data-step="follow"]')
    page.wait_for_selector("#robot-box", timeout=10000)
    box0 = [float(page.get_attribute("#robot-box", k)) for k in ("x", "y")]
    page.wait_for_function(  # the overlay's box moves with the robot
        f"""(() => {{ const r = document.getElementById('robot-box'); if (!r) return false;
          const du = r.x.baseVal.value - {box0[0]}, dv = r.y.baseVal.value - {box0[1]};
          return Math.hypot(du, dv) > 8; }})()""",
        timeout=30000,
    )
    screenshot(page, "follow_running")
    moving = truth.since(time.monotonic() - 1.0)
    assert (
        math.dist((moving[0]["x_m"], moving[0]["y_m"]), (moving[-1]["x_m"], moving[-1]["y_m"]))
        > 0.03
    )
    t_escape = time.monotonic()
    page.keyboard.press("Escape")
    time.sleep(2.0)
    after = [(d["x_m"], d["y_m"]) for d in truth.since(t_escape)]
    assert len(after) > 10
    # Stopped within 10 cm of where it was at Escape (0.2 m/s, the sim's 0.08 s latency,
    # 0.12 s lag and 1 m/s^2), and standing still from 1 s on.
    assert max(math.dist(after[0], p) for p in after) < 0.10
    still = [(d["x_m"], d["y_m"]) for d in truth.since(t_escape + 1.0)]
    assert max(math.dist(still[0], p) for p in still) < 0.01
    # The step then writes its plot and ends; a loaded machine takes seconds for that.
    assert wait_for(lambda: "follow" in session.runner.status()["finished"], 15.0)
    state = session.runner.status()["finished"]["follow"]
    assert state["state"] == "stopped" and session.hub.overlay.command.is_zero
    page.wait_for_selector("#result-follow img", timeout=10000)
    screenshot(page, "follow_stopped")
    assert page.errors == []

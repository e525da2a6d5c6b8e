"""Two robots on the page in a real browser: a path drawn with the mouse for one robot,
the fleet step telling the robots apart, the robots table and boxes, and Escape
stopping every robot (the simulator as a service, its truth read by the test)."""

import json
import math
import time

import pytest

from gui.kit import click_at, open_tab, screenshot, wait_for

pytestmark = pytest.mark.slow


def _robot(d, name):
    return next(r for r in d["robots"] if r["name"] == name)


def _ahead(r, wh, length_px=60.0):
    """From the robot's image point along its image heading."""
    u0 = (r["box_xyxy_px"][0] + r["box_xyxy_px"][2]) / 2
    v0 = (r["box_xyxy_px"][1] + r["box_xyxy_px"][3]) / 2
    a = r["phi_image_rad"]
    u1, v1 = u0 + length_px * math.cos(a), v0 - length_px * math.sin(a)
    assert 5 < u1 < wh[0] - 5 and 5 < v1 < wh[1] - 5, (u1, v1)
    return [(u0, v0), (u1, v1)]


def test_a_path_drawn_for_one_robot_of_two_and_escape_stops_every_robot(
    fleet_sim_session, page, deployment
):
    url, session, truth = fleet_sim_session
    wh = session.hub.image_wh
    open_tab(page, url, "draw")
    page.check('input[name="shape"][value="path"]')
    page.select_option("#draw-robot", "robot2")
    page.click("#draw-edit")
    click_at(page, "#overlay", wh, _ahead(_robot(truth.latest(), "robot2"), wh))
    page.click("#draw-save")
    page.wait_for_function(
        "document.getElementById('message').textContent.includes('saved the path of robot2')"
    )
    page.click("#draw-done")
    saved = json.loads((deployment / "follow" / "paths" / "robot2.json").read_text())
    assert saved["image_wh"] == list(wh) and len(saved["corners_px"]) == 2
    assert not (deployment / "follow" / "path.json").exists()
    page.wait_for_selector("#path-robot2")
    page.click('.tabs button[data-tab="run"]')
    start = {n: _robot(truth.latest(), n) for n in ("robot1", "robot2")}
    page.click('button[data-step="follow_fleet"]')
    page.wait_for_function(  # told apart by its probe, then on its way
        """(() => { const r = document.querySelector('#robots-table tr[data-robot="robot2"]');
          return r && r.querySelector('.robot-state').textContent.startsWith('driving'); })()""",
        timeout=30000,
    )
    page.wait_for_selector("#robot-box-robot2")
    assert session.hub.robots()[1]["track"] is not None

    def moved(name):
        now = _robot(truth.latest(), name)
        return math.dist((start[name]["x_m"], start[name]["y_m"]), (now["x_m"], now["y_m"]))

    assert wait_for(lambda: moved("robot2") > 0.05, 15.0)  # it turned back to its path, drove
    screenshot(page, "fleet_running")
    assert moved("robot1") < 0.01  # no path: it stood
    assert page.text_content('#robots-table tr[data-robot="robot1"] .robot-state') == "not driven"
    t_escape = time.monotonic()
    page.keyboard.press("Escape")
    time.sleep(2.0)
    still = truth.since(t_escape + 1.0)
    assert len(still) > 5
    for name in ("robot1", "robot2"):
        xy = [(_robot(d, name)["x_m"], _robot(d, name)["y_m"]) for d in still]
        assert max(math.dist(xy[0], p) for p in xy) < 0.01, name
    assert wait_for(lambda: session.runner.current.state != "running", 15.0)
    assert session.runner.current.state == "stopped"
    assert page.errors == []

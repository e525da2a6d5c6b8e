"""The steps that drive the robot, started and operated from the page, in the simulator.

The GUI starts `camservo sim serve` itself (the `sim_session` fixture); the simulator's
published truth checks what the robot did. The spin procedure is operated with the
page's buttons; the wander runs inside a geofence drawn with the mouse, with the
perception hook's true box standing in for a trained detector.
"""

import itertools
import json
import math
import time

import pytest

from gui.kit import click_at, screenshot, wait_for

TURNTABLE = {  # the turtlebot2's turn model as the simulator's spins measure it
    "schema": "camservo.rotation",
    "version": 1,
    "commanded_omega_radps": 1.5,
    "s_per_rad": 0.681,
    "s_per_rad_std": 0.004,
    "effective_omega_radps": 1.468,
    "per_spin_s_per_rad": [0.679, 0.683, 0.681],
}


def _turned_rad(samples: list[dict]) -> float:
    """The robot's total turn over truth samples (unwrapped yaw)."""
    total = 0.0
    for a, b in itertools.pairwise(samples):
        total += math.remainder(b["yaw_rad"] - a["yaw_rad"], 2 * math.pi)
    return abs(total)


def _wait_button(page, selector: str, timeout_ms: int = 20000) -> None:
    page.wait_for_function(f"!document.querySelector('{selector}').disabled", timeout=timeout_ms)


@pytest.mark.slow
def test_spin_procedure_with_the_page_buttons(sim_session, page, deployment):
    url, session, truth = sim_session
    with (deployment / "deployment.yaml").open("a") as f:
        f.write("spin: {places: 2, turns: 1, settle_s: 0.3}\n")
    page.goto(url + "/")
    page.wait_for_function("window.camservoView.frames >= 3", timeout=20000)
    page.click('.tabs button[data-tab="spins"]')
    page.click("#spin-start")
    for place in range(2):
        _wait_button(page, "#spin-placed")
        assert page.locator("#spin-done").is_disabled()
        t_placed = time.monotonic()
        page.click("#spin-placed")
        _wait_button(page, "#spin-done")
        # The operator presses Spin done once the robot has made its one full turn.
        assert wait_for(lambda t=t_placed: _turned_rad(truth.since(t)) > 2 * math.pi, 30)
        if place == 0:
            screenshot(page, "spin_running")
        t_done = time.monotonic()
        page.click("#spin-done")
        time.sleep(2.0)
        # It stops at Spin done: the command is zero from the next frame, and the
        # simulated base's latency, lag and deceleration from 1.5 rad/s add about 50
        # degrees. From 1 s on it stands still.
        assert _turned_rad(truth.since(t_done)) < math.pi / 2
        assert _turned_rad(truth.since(t_done + 1.0)) < 0.02
    wait_for(lambda: session.runner.status()["finished"].get("spin") is not None, 20)
    state = session.runner.status()["finished"]["spin"]
    assert state["state"] == "done", state
    spins = json.loads((deployment / "spin" / "recording" / "spins.json").read_text())
    assert len(spins["spins"]) == 2 and spins["turns"] == 1
    for s in spins["spins"]:
        assert s["last_frame"] > s["first_frame"] + 10  # 1 turn at 10 fps is about 4 s
    page.wait_for_function(
        "document.getElementById('spin-phase').textContent.length > 0", timeout=5000
    )
    screenshot(page, "spin_done")
    assert page.errors == []


def _fence_around(d: dict, wh: tuple[int, int], half_px: float = 55.0) -> list[tuple]:
    x1, y1, x2, y2 = d["box_xyxy_px"]
    u, v = (x1 + x2) / 2, (y1 + y2) / 2
    u = min(max(u, half_px + 5), wh[0] - half_px - 5)
    v = min(max(v, half_px + 5), wh[1] - half_px - 5)
    return [(u - half_px, v - half_px), (u + half_px, v - half_px),
            (u + half_px, v + half_px), (u - half_px, v + half_px)]  # fmt: skip


def _inside(p: tuple[float, float], fence: list[tuple], margin_px: float) -> bool:
    us, vs = [q[0] for q in fence], [q[1] for q in fence]
    return (
        min(us) - margin_px <= p[0] <= max(us) + margin_px
        and min(vs) - margin_px <= p[1] <= max(vs) + margin_px
    )


@pytest.mark.slow
def test_wander_inside_a_geofence_drawn_on_the_page(sim_session, page, deployment):
    url, session, truth = sim_session
    (deployment / "spin").mkdir(exist_ok=True)
    (deployment / "spin" / "rotation.json").write_text(json.dumps(TURNTABLE))
    wh = session.hub.image_wh
    page.goto(url + "/")
    page.wait_for_function("window.camservoView.frames >= 3", timeout=20000)
    page.click('.tabs button[data-tab="draw"]')
    page.click("#draw-edit")
    fence = _fence_around(truth.latest(), wh)
    click_at(page, "#overlay", wh, fence)
    page.click("#draw-save")
    page.wait_for_selector("#message.ok")
    page.click("#draw-done")
    page.click('.tabs button[data-tab="run"]')
    page.fill("#opt-minutes", "0.4")
    t0 = time.monotonic()
    page.click('button[data-step="wander"]')
    page.wait_for_selector("#robot-box", timeout=10000)
    assert wait_for(lambda: session.runner.status()["finished"].get("wander") is not None, 60)
    state = session.runner.status()["finished"]["wander"]
    assert state["state"] == "done", state
    assert state["result"]["frames"] > 150 and state["result"]["turns"] >= 1, state
    samples = [d for d in truth.since(t0) if d["box_xyxy_px"] is not None]
    # It drove (not a spin on the spot) ...
    centres = [((d["box_xyxy_px"][0] + d["box_xyxy_px"][2]) / 2,
                (d["box_xyxy_px"][1] + d["box_xyxy_px"][3]) / 2) for d in samples]  # fmt: skip
    assert max(math.dist(centres[0], c) for c in centres) > 20
    # ... and its box centre stayed inside the drawn fence, give or take one box size.
    box_px = max(samples[0]["box_xyxy_px"][2] - samples[0]["box_xyxy_px"][0], 10)
    assert all(_inside(c, fence, box_px) for c in centres)
    time.sleep(1.0)
    still = [(d["x_m"], d["y_m"]) for d in truth.since(time.monotonic() - 0.5)]
    assert max(math.dist(still[0], p) for p in still) < 0.01  # stopped at the end
    assert (deployment / "wander" / "recording").is_dir()
    page.wait_for_selector("#result-wander img", timeout=10000)
    screenshot(page, "wander_done")
    assert page.errors == []

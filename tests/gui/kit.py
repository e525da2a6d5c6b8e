"""Helpers of the GUI tests: fake devices, a spin recording, waiting, screenshots."""

import json
import math
import threading
import time
from pathlib import Path

import numpy as np

from camservo.config import write_json
from camservo.fleet.identify import Seen
from camservo.io.base import FrameSource, RobotLink
from camservo.io.recording import Recorder
from camservo.spin.schema import SPINS_FILE, SpinSession, SpinSpan
from camservo.types import Box, Frame, RobotPose

W, H = 160, 120
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "gui"
SPIN = (5, 20)  # first and last frame of the fixture's one spin
LOCAL = "http://127.0.0.1"  # a session without a token answers only loopback Host names


class FakeCamera(FrameSource):
    """Frames at fps, stamped on the monotonic clock as a real camera's are."""

    def __init__(self, fps=20.0, wh=(W, H)):
        self.period_s, self.wh = 1.0 / fps, wh
        self.index, self.next_s = 0, time.monotonic()
        self.closed = False

    def read_within(self, timeout_s):
        if self.closed:
            raise StopIteration
        wait_s = self.next_s - time.monotonic()
        if wait_s > timeout_s:
            time.sleep(timeout_s)
            return None
        time.sleep(max(0.0, wait_s))
        self.next_s = max(self.next_s + self.period_s, time.monotonic())
        image = np.full((self.wh[1], self.wh[0], 3), 90, np.uint8)
        image[:, (self.index * 2) % self.wh[0]] = 255  # a moving line: each frame differs
        self.index += 1
        return Frame(image, time.monotonic(), self.index - 1)

    def read(self):
        return self.read_within(1.0)

    def close(self):
        self.closed = True


class FakeRobot(RobotLink):
    def __init__(self):
        self.sent, self.lock = [], threading.Lock()
        self.closed = False

    def send(self, twist):
        with self.lock:
            self.sent.append((time.monotonic(), twist))
        return twist

    def close(self):
        self.stop()
        self.closed = True

    def last(self):
        with self.lock:
            return self.sent[-1][1] if self.sent else None


class StillPerception:
    """Sees the robot standing at the path's first corner, facing along it (for the
    follow step without a trained model): the follower drives forward."""

    def __init__(self, u=30.0, v=60.0, phi=0.0):
        self.u, self.v, self.phi = u, v, phi

    def reset(self):
        pass

    def observe(self, frame):
        box = Box(self.u - 6, self.v - 6, self.u + 6, self.v + 6)
        return RobotPose(self.u, self.v, self.phi, box, frame.t_s, 0.9, 0.95)


def write_spin_recording(root: Path) -> None:
    """A spin recording of 26 frames, one spin from frame 5 to 20, with its spins.json."""
    rec_dir = root / "spin" / "recording"
    rec_dir.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    with Recorder(rec_dir) as rec:
        for i in range(26):
            image = rng.integers(60, 120, (H, W, 3), dtype=np.uint8)
            cu = 80 + 20 * math.cos(i / 3)
            image[50:70, int(cu) - 8 : int(cu) + 8] = 20
            rec.write_frame(Frame(image, 0.1 * i, i))
    session = SpinSession(
        image_wh=(W, H),
        commanded_omega_radps=1.5,
        turns=1,
        spins=[SpinSpan(first_frame=SPIN[0], last_frame=SPIN[1], t_first_s=0.5, t_last_s=2.0)],
    )
    write_json(session, rec_dir / SPINS_FILE)


def wait_for(condition, timeout_s, every_s=0.02):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(every_s)
    return condition()


def screenshot(page, name):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


# --- the page, driven with the mouse (Playwright) ---


def open_tab(page, url, tab):
    """The page at url once its live view shows, on one of its tabs."""
    page.goto(url + "/")
    page.wait_for_function("window.camservoView.frames >= 3", timeout=20000)
    page.click(f'.tabs button[data-tab="{tab}"]')


def to_screen(page, selector, u, v, wh):
    bb = page.locator(selector).bounding_box()
    return bb["x"] + u * bb["width"] / wh[0], bb["y"] + v * bb["height"] / wh[1]


def click_at(page, selector, wh, points):
    for u, v in points:
        page.mouse.click(*to_screen(page, selector, u, v, wh))


def drag(page, selector, wh, a, b):
    page.mouse.move(*to_screen(page, selector, *a, wh))
    page.mouse.down()
    page.mouse.move(*to_screen(page, selector, *b, wh), steps=6)
    page.mouse.up()


def write_wanted_box_labels(root: Path, frame: int) -> None:
    """A labels.json whose label step asked for one more box on frame of the one spin."""
    labels = {
        "schema": "camservo.spin_labels",
        "method": "motion",
        "image_wh": [W, H],
        "frames": [{"frame": SPIN[0], "spin": 0, "box_xyxy_px": [60, 45, 100, 75]}],
        "wanted_boxes": [{"spin": 0, "frame": frame}],
    }
    (root / "spin" / "labels.json").write_text(json.dumps(labels))


class FakeFleet:
    """Robots that move as they are told, for the page's fleet step: each robot's link
    turns its commands into motion in the picture (PX_PER_M pixels a metre), and look()
    sees every robot's box and image heading under a track id of its own."""

    PX_PER_M = 100.0
    HALF_PX = 6.0

    def __init__(self, poses):  # name -> (u_px, v_px, phi_rad)
        self.poses = {n: list(p) for n, p in poses.items()}
        self.links = {n: FakeRobot() for n in poses}
        self.track_of = {n: 10 + 7 * k for k, n in enumerate(reversed(list(poses)))}
        self.t_s = time.monotonic()
        self.lock = threading.Lock()

    def _move(self):
        now = time.monotonic()
        dt, self.t_s = now - self.t_s, now
        for name, pose in self.poses.items():
            twist = self.links[name].last()
            if twist is None:
                continue
            pose[2] += twist.omega_radps * dt
            pose[0] += twist.v_mps * dt * self.PX_PER_M * math.cos(pose[2])
            pose[1] -= twist.v_mps * dt * self.PX_PER_M * math.sin(pose[2])

    def look(self, frame):
        with self.lock:
            self._move()
            seen = {}
            for name, (u, v, phi) in self.poses.items():
                box = Box(u - self.HALF_PX, v - self.HALF_PX, u + self.HALF_PX, v + self.HALF_PX)
                seen[self.track_of[name]] = Seen(box, phi % math.tau, 0.9, 0.95)
            return seen

"""A real MJPEG stream killed and restarted under the follow loop: stop, then resume."""

import threading
import time

import numpy as np
import pytest

from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.run import run_follow
from camservo.interrupt import StopRequest
from camservo.io.base import RobotLink
from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.mjpeg import MjpegServer
from camservo.types import STOP, Box, RobotPose
from netutil import free_port

PATH = ImagePath(image_wh=(64, 48), corners_px=[(2, 24), (62, 24)])


class StillRobotSeen:
    """Sees the robot on the path, facing along it, in every frame it is given."""

    tracker = None

    def observe(self, frame):
        return RobotPose(20, 24, 0.0, Box(15, 19, 25, 29), frame.t_s, 0.9, 0.9)


class Commands(RobotLink):
    def __init__(self):
        self.sent = []

    def send(self, twist):
        self.sent.append((time.monotonic(), twist))
        return twist


def publish_until(server, stop):
    """A live camera: sensor noise makes every frame differ (an unchanged picture while
    the robot is told to move is a frozen camera, and stops it)."""
    rng = np.random.default_rng(0)
    while not stop.is_set():
        server.publish(
            np.full((48, 64, 3), 90, np.uint8) + rng.integers(0, 8, (48, 64, 3), np.uint8)
        )
        time.sleep(0.05)


@pytest.mark.slow
def test_stream_killed_and_restarted_stops_then_resumes():
    port = free_port()
    server, stop_pub = MjpegServer(port=port), threading.Event()
    threading.Thread(target=publish_until, args=(server, stop_pub), daemon=True).start()
    camera = OpenCvCamera(CameraConfig(source=f"http://127.0.0.1:{port}/stream.mjpg"))
    robot, request = Commands(), StopRequest()
    times = {}

    def outage():
        time.sleep(2.0)
        stop_pub.set()
        server.close()
        times["down"] = time.monotonic()
        time.sleep(2.0)
        again, stop_again = MjpegServer(port=port), threading.Event()
        threading.Thread(target=publish_until, args=(again, stop_again), daemon=True).start()
        times["up"] = time.monotonic()
        time.sleep(4.0)
        request.request()
        stop_again.set()
        again.close()

    threading.Thread(target=outage, daemon=True).start()
    follower = PathFollower(PATH, FollowerConfig(), reference_size_px=10.0)
    # This robot is seen standing still whatever it is told: no stall check.
    safety = SafetyConfig(give_up_s=30.0, stall_box_widths=0.0)
    summary = run_follow(camera, robot, StillRobotSeen(), follower, safety, stop_request=request)
    down, up = times["down"], times["up"]
    during = [tw for t, tw in robot.sent if down + safety.frame_timeout_s + 0.2 < t < up]
    assert during and all(tw.is_zero for tw in during)
    assert any(not tw.is_zero for t, tw in robot.sent if t < down)
    assert any(not tw.is_zero for t, tw in robot.sent if t > up)  # resumed
    assert summary.stops["stale frame"] > 0 and summary.interrupted
    assert robot.sent[-1][1] == STOP

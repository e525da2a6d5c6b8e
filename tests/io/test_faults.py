"""A control loop on a real camera stream and a real Zenoh link, with the camera failing.

While no frame comes the loop does not call send, so the link's watchdog zeroes the
robot; when frames return the loop drives again; after give_up_s the loop ends and the
link's close sends zero.
"""

import threading
import time

import cv2
import numpy as np
import pytest

from camservo.errors import CamservoError
from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.mjpeg import MjpegServer
from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink, open_session
from camservo.types import Twist
from netutil import free_port


class Feed:
    def __init__(self, port=0):
        self.server = MjpegServer(port=port)
        self.on = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        img = np.full((48, 64, 3), 80, np.uint8)
        while self.on:
            self.server.publish(cv2.circle(img.copy(), (32, 24), 8, (255, 255, 255), -1))
            time.sleep(1 / 30)

    def close(self):
        self.on = False
        self.thread.join()
        self.server.close()


@pytest.mark.slow
def test_camera_outage_zeroes_the_robot_then_resumes_then_gives_up():
    robot_port = free_port()
    robot_side = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{robot_port}"]))
    got, lock = [], threading.Lock()

    def on_cmd(sample):
        with lock:
            got.append((time.monotonic(), cdr_to_twist(sample.payload.to_bytes())))

    sub = robot_side.declare_subscriber("cmd_vel", on_cmd)
    feed = Feed()
    camera_port = feed.server.port
    link = ZenohRobotLink(
        ZenohLinkConfig(
            zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{robot_port}"], listen=[]),
            watchdog_s=0.3,
            repeat_hz=20,
        )
    )
    cam = OpenCvCamera(CameraConfig(source=feed.server.url, give_up_s=3.0, backoff_s=0.1))
    events = {}

    def control_loop():
        try:
            with link, cam:
                for _ in cam:
                    link.send(Twist(0.3, 0.0))
        except CamservoError as err:
            events["gave_up"] = (time.monotonic(), str(err))

    loop = threading.Thread(target=control_loop)
    loop.start()
    try:
        time.sleep(1.5)
        feed.close()
        t_out = time.monotonic()
        time.sleep(1.0)
        with lock:
            during = [tw for t, tw in got if t_out + 0.3 + 0.4 < t < t_out + 1.0]
        assert during and all(tw.is_zero for tw in during)  # the watchdog stopped it
        feed = Feed(port=camera_port)  # frames return
        t_back = time.monotonic()
        deadline = t_back + 8
        while time.monotonic() < deadline:
            with lock:
                if any(t > t_back and not tw.is_zero for t, tw in got):
                    break
            time.sleep(0.05)
        with lock:
            assert any(t > t_back and not tw.is_zero for t, tw in got), "did not resume"
        feed.close()  # and now for good
        loop.join(timeout=20)
        assert "gave_up" in events and "no frame for 3 s" in events["gave_up"][1]
        time.sleep(0.3)
        with lock:
            assert got[-1][1].is_zero
    finally:
        if feed.on:
            feed.close()
        loop.join(timeout=5)
        sub.undeclare()
        robot_side.close()

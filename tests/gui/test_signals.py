"""`camservo gui` ended by a signal (systemctl stop, docker stop, a closed terminal, Ctrl-C)
while teleop drives: zero is the last command on the robot's Zenoh key, and it exits.

The GUI runs as the command (under two seconds a case), in its own process, on a video
file and a Zenoh link to a subscriber here on loopback, as it would drive a real robot
through its ROS 2 bridge.
"""

import json
import signal
import subprocess
import sys
import threading
import time
import urllib.request

import cv2
import numpy as np
import pytest

from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, open_session
from gui.kit import wait_for
from netutil import free_port

CLI = "from camservo.cli.main import main; main()"
OMEGA_RADPS = -0.8


class Robot:
    """The robot's side of the link: every command that arrives on cmd_vel."""

    def __init__(self, port):
        self.session = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
        self.got, self.lock = [], threading.Lock()
        self.sub = self.session.declare_subscriber("cmd_vel", self._on)

    def _on(self, sample):
        with self.lock:
            self.got.append(cdr_to_twist(sample.payload.to_bytes()))

    def commands(self):
        with self.lock:
            return list(self.got)

    def close(self):
        self.session.close()


def write_video(path, frames=100, wh=(160, 120)):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, wh)
    for i in range(frames):
        image = np.full((wh[1], wh[0], 3), 90, np.uint8)
        image[:, (i * 2) % wh[0]] = 255
        out.write(image)
    out.release()


def teleop(url):
    body = json.dumps({"v_mps": 0.0, "omega_radps": OMEGA_RADPS}).encode()
    request = urllib.request.Request(
        f"{url}/api/teleop",
        body,
        {"Content-Type": "application/json", "X-Camservo-Client": "test"},
    )
    with urllib.request.urlopen(request, timeout=5) as r:
        assert r.status == 200


def answers(url):
    try:
        with urllib.request.urlopen(f"{url}/api/state", timeout=1) as r:
            return r.status == 200
    except OSError:
        return False


@pytest.mark.parametrize(
    "sig",
    [
        signal.SIGTERM,  # the fast lane's; the others take the same path, in make test
        pytest.param(signal.SIGHUP, marks=pytest.mark.slow),
        pytest.param(signal.SIGINT, marks=pytest.mark.slow),
    ],
    ids=["SIGTERM", "SIGHUP", "SIGINT"],
)
def test_a_signal_during_teleop_ends_the_gui_with_zero_sent(tmp_path, sig):
    root = tmp_path / "deploy"
    root.mkdir()
    # Neither the dead-man nor the link's watchdog may send the zero in the test's stead.
    (root / "deployment.yaml").write_text(
        "gui: {deadman_s: 2.0}\ndevices: {robot: {watchdog_s: 10}}\n"
    )
    video = tmp_path / "camera.avi"
    write_video(video)
    zenoh_port, http_port = free_port(), free_port()
    robot = Robot(zenoh_port)
    args = ["gui", "-d", str(root), "--camera", str(video), "--port", str(http_port)]
    args += ["--zenoh-connect", f"tcp/127.0.0.1:{zenoh_port}"]
    proc = subprocess.Popen(
        [sys.executable, "-c", CLI, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    url = f"http://127.0.0.1:{http_port}"
    try:
        assert wait_for(lambda: answers(url) or proc.poll() is not None, 60, every_s=0.1)
        assert proc.poll() is None, proc.communicate()[0][-2000:]

        def turning():
            teleop(url)
            return any(c.omega_radps == pytest.approx(OMEGA_RADPS) for c in robot.commands())

        assert wait_for(turning, 10, every_s=0.1), robot.commands()[-5:]
        teleop(url)
        t_signal = time.monotonic()
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
        ended_after_s = time.monotonic() - t_signal
        time.sleep(0.3)  # the last samples on their way
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        robot.close()
    commands = robot.commands()
    assert commands[-1].is_zero, commands[-5:]
    assert proc.returncode == 0, out[-2000:]
    assert "robot stopped" in out and "Traceback" not in out, out[-2000:]
    print(f"{signal.Signals(sig).name}: ended after {ended_after_s:.2f} s, last {commands[-1]}")

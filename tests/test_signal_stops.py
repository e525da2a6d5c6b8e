"""`camservo spin` in its own process, driving a stand-in robot over loopback (an MJPEG
camera and a Zenoh cmd_vel subscriber in this process): Ctrl-C, SIGTERM and SIGHUP each
stop the robot (zero is the last command it gets) and end the process."""

import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from camservo.io.mjpeg import MjpegServer
from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, open_session
from netutil import free_port

CLI = "from camservo.cli.main import main; main()"


class StandIn:
    """A camera (a still grey picture at 15 frames/s) and a robot that logs commands."""

    def __init__(self):
        self.camera = MjpegServer("127.0.0.1", 0)
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.session = open_session(ZenohConfig(listen=[self.endpoint]))
        self.commands, self.lock = [], threading.Lock()
        self.sub = self.session.declare_subscriber("cmd_vel", self._on_command)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._frames, daemon=True)
        self._thread.start()

    def _frames(self):
        image = np.full((120, 160, 3), 128, np.uint8)
        while not self._done.wait(1 / 15):
            self.camera.publish(image)

    def _on_command(self, sample):
        with self.lock:
            self.commands.append((time.monotonic(), cdr_to_twist(sample.payload.to_bytes())))

    def received(self):
        with self.lock:
            return list(self.commands)

    def wait_moving(self, proc, timeout_s=30):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and proc.poll() is None:
            if any(not twist.is_zero for _, twist in self.received()):
                return
            time.sleep(0.05)
        raise AssertionError(f"the robot never moved: {proc.communicate(timeout=10)}")

    def close(self):
        self._done.set()
        self._thread.join()
        self.sub.undeclare()
        self.session.close()
        self.camera.close()


@pytest.fixture
def stand_in():
    robot = StandIn()
    yield robot
    robot.close()


def start_spin(stand_in, root, *args):
    root.mkdir()
    (root / "deployment.yaml").write_text("spin: {places: 2, turns: 1, settle_s: 0.3}\n")
    real = ["--camera", f"http://127.0.0.1:{stand_in.camera.port}/stream.mjpg"]
    real += ["--zenoh-connect", stand_in.endpoint]
    return subprocess.Popen(
        [sys.executable, "-c", CLI, "spin", "-d", str(root), *real, *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def assert_stopped_for_good(stand_in, t_signal):
    time.sleep(0.3)  # anything still in flight arrives
    commands = stand_in.received()
    assert commands[-1][1].is_zero
    last_moving = max(t for t, twist in commands if not twist.is_zero)
    zeros_after = [twist for t, twist in commands if t > last_moving]
    assert zeros_after and all(twist.is_zero for twist in zeros_after)
    return last_moving - t_signal


SPIN_S = 1.5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_each_stop_signal_mid_spin_sends_zero_and_ends_spin(stand_in, tmp_path, name):
    proc = start_spin(stand_in, tmp_path / "d", "--spin-seconds", str(SPIN_S))
    try:
        stand_in.wait_moving(proc)
        time.sleep(0.2)
        t_signal = time.monotonic()
        proc.send_signal(getattr(signal, name))
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "interrupted, kept" in out
    # The spin under way stops at once (it used to run to its end, up to SPIN_S).
    assert assert_stopped_for_good(stand_in, t_signal) < 0.5
    assert (tmp_path / "d" / "spin" / "recording" / "spins.json").is_file()


def test_sigterm_while_waiting_for_the_operator_ends_the_spins(stand_in, tmp_path):
    proc = start_spin(stand_in, tmp_path / "d")  # the console operator: Enter to go on
    try:
        deadline = time.monotonic() + 30
        while not stand_in.received() and time.monotonic() < deadline:
            time.sleep(0.05)  # the link is up: it sends zero while nobody commands
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)  # stdin stays open: nobody presses Enter or closes it
        _, err = proc.communicate()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    # It ends (before a spin there is no spin to keep, so the step says so in one line).
    assert proc.returncode in (0, 2) and "Traceback" not in err, err
    assert all(twist.is_zero for _, twist in stand_in.received())

"""The robot agent runs on a robot's small computer (a Raspberry Pi): `camservo
robot-agent`, `--version` and `-h` work in an interpreter where torch, OpenCV, the
simulator, the detector's runtimes and the web server cannot be imported."""

import signal
import subprocess
import sys
import threading
import time

from benchmarks.ros2_parts.agent_run import BLOCKER

from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.types import Twist
from netutil import free_port

# An interpreter without the heavy modules: each import of one, however deep, fails.
LIGHT_CLI = BLOCKER


def light_camservo(*args):
    return [sys.executable, "-c", LIGHT_CLI, *args]


def test_version_and_help_need_none_of_the_heavy_modules():
    version = subprocess.run(light_camservo("--version"), capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.startswith("camservo "), version.stderr
    for args in (["-h"], ["robot-agent", "-h"]):
        shown = subprocess.run(light_camservo(*args), capture_output=True, text=True)
        assert shown.returncode == 0 and "Usage:" in shown.stdout, shown.stderr


def read_lines(stream, into):
    threading.Thread(target=lambda: into.extend(stream), daemon=True).start()


def wait_for(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "not in time"
        time.sleep(0.05)


def test_the_robot_agent_drives_and_stops_without_the_heavy_modules():
    port = free_port()
    args = ["robot-agent", "--driver", "print", "--msg-type", "TwistStamped"]
    proc = subprocess.Popen(
        light_camservo(*args, "--listen", f"tcp/127.0.0.1:{port}"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    out = []
    try:
        read_lines(proc.stdout, out)
        wait_for(lambda: any(line.startswith("robot agent:") for line in out), 30)
        link_cfg = ZenohLinkConfig(
            msg_type="TwistStamped",
            zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]),
        )
        with ZenohRobotLink(link_cfg) as link:
            wait_for(lambda: link.reachable, 5)
            link.send(Twist(0.25, -0.5))
            wait_for(lambda: any("v_mps=+0.250" in line for line in out), 5)
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    err = proc.stderr.read()
    assert proc.returncode == 0, err
    assert "blocked" not in err and "Traceback" not in err
    wait_for(lambda: out and out[-1].startswith("stopped:"), 5)
    assert any("omega_radps=-0.500" in line for line in out)

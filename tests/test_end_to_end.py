"""The whole deployment with no human, then `camservo follow` across processes.

`camservo demo --profile small` (320x240) spins, labels, trains the detector, wanders,
labels and trains the orientation network, and follows a taped track: about 10 minutes
on 2 cores. Then the same deployment drives `camservo sim serve` in another process,
through its MJPEG stream and Zenoh cmd_vel over loopback, as it would a real robot.
"""

import json
import math
import signal
import subprocess
import sys
import threading
import time

import pytest

from camservo.io.zenoh_link import ZenohConfig, open_session
from netutil import free_port

pytestmark = pytest.mark.slow
CLI = "from camservo.cli.main import main; main()"


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e") / "demo"
    out = subprocess.run(
        [sys.executable, "-c", CLI, "demo", "--out", str(root), "--profile", "small"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return root, out.stdout


def test_demo_runs_every_step_and_reports(demo):
    root, stdout = demo
    summary = json.loads((root / "summary.json").read_text())
    assert list(summary["step_s"]) == [
        "spin",
        "label spins",
        "train detector",
        "wander",
        "label orientation",
        "train orientation",
        "follow",
    ]
    assert (root / "report.md").is_file() and (root / "follow.png").is_file()
    assert summary["detector_map50"] > 0.9
    assert summary["orientation_test_median_deg"] < 10.0
    assert summary["follow_completed"], summary
    assert summary["follow_max_xte_m"] < 0.25
    assert "follow_completed" in stdout  # the summary table on the terminal


def served_sim(root, tmp_path):
    """`camservo sim serve` with the demo's room and camera, the robot on the first corner."""
    cfg = json.loads((root / "follow" / "taped_corners_m.json").read_text())["corners_m"]
    (x0, y0), (x1, y1) = cfg[0], cfg[1]
    sim_yaml = tmp_path / "serve.yaml"
    sim_yaml.write_text(
        "room: office_1\ncamera: {width_px: 320, height_px: 240, fps: 10}\n"
        f"start_xy_m: [{x0}, {y0}]\nstart_yaw_deg: {math.degrees(math.atan2(y1 - y0, x1 - x0))}\n"
    )
    http_port, zenoh_port = free_port(), free_port()
    args = ["sim", "serve", "--config", str(sim_yaml), "--port", str(http_port)]
    args += ["--zenoh-listen", f"tcp/127.0.0.1:{zenoh_port}"]
    proc = subprocess.Popen(
        [sys.executable, "-c", CLI, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, http_port, zenoh_port


def test_follow_drives_the_served_simulator_over_loopback(demo, tmp_path):
    root, _ = demo
    proc, http_port, zenoh_port = served_sim(root, tmp_path)
    session = open_session(ZenohConfig(connect=[f"tcp/127.0.0.1:{zenoh_port}"], listen=[]))
    truths, lock = [], threading.Lock()

    def on_truth(sample):
        with lock:
            truths.append((time.monotonic(), json.loads(sample.payload.to_bytes())))

    sub = session.declare_subscriber("camservo/sim/truth", on_truth)
    try:
        deadline = time.monotonic() + 60
        while not truths and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert truths, "the simulator did not start serving"
        args = ["follow", "-d", str(root), "--max-seconds", "150"]
        args += ["--camera", f"http://127.0.0.1:{http_port}/stream.mjpg"]
        args += ["--zenoh-connect", f"tcp/127.0.0.1:{zenoh_port}"]
        follow = subprocess.run(
            [sys.executable, "-c", CLI, *args],
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert follow.returncode == 0, follow.stdout[-3000:] + follow.stderr[-3000:]
        assert "reached the last corner" in follow.stdout
        t_end = time.monotonic()
        time.sleep(1.5)
        with lock:
            start = truths[0][1]
            after = [d for t, d in truths if t > t_end + 0.5]
        assert math.dist((start["x_m"], start["y_m"]), (after[0]["x_m"], after[0]["y_m"])) > 1.0
        drift = math.dist((after[0]["x_m"], after[0]["y_m"]), (after[-1]["x_m"], after[-1]["y_m"]))
        assert drift < 0.02  # stopped at the end
        assert (root / "follow" / "recording").is_dir()
    finally:
        sub.undeclare()
        session.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()

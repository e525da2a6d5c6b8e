"""The whole deployment with no human, then the steps across processes.

`camservo demo --profile small` (640x480, a shorter deployment than the default) spins,
labels, trains the detector, wanders, labels and trains the orientation network, and
runs the path follower along a taped track: the robot must reach the last corner with a
bounded cross-track error, measured on the floor by the simulator's ground truth. Then
the same deployment drives `camservo sim serve` in another process, through its MJPEG
stream and Zenoh cmd_vel over loopback, as it would a real robot: `camservo spin` (timed
spins), `camservo wander` (detector and turn model only) and `camservo follow`.

The follow run across processes relaxes the heading-confidence stop: it checks that
commands flow both ways, not the path (the demo's run does that).
"""

import itertools
import json
import math
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml

from camservo.io.recording import Recording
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
        timeout=2400,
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
    assert (root / "report.md").read_text().startswith("# camservo demo: office_1")
    assert summary["detector_map50"] > 0.9
    assert summary["wander_detected_share"] > 0.95 and summary["labelled_frames"] > 500
    assert math.isfinite(summary["heading_median_deg_labels"])
    assert math.isfinite(summary["heading_median_deg_true"])
    # The robot reached the end of the taped track, near it all the way (measured 7.9 cm).
    assert summary["follow_completed"], summary["follow_fault"]
    assert summary["follow_max_xte_m"] < 0.15 and summary["follow_end_error_m"] < 0.15
    assert "detector_map50" in stdout  # the summary table on the terminal


class Served:
    """`camservo sim serve` with the demo's room and camera, the robot on the first corner."""

    def __init__(self, root, tmp_path):
        corners = json.loads((root / "follow" / "taped_corners_m.json").read_text())["corners_m"]
        (x0, y0), (x1, y1) = corners[0], corners[1]
        camera = yaml.safe_load((root / "deployment.yaml").read_text())["sim"]["camera"]
        self.image_wh = [camera["width_px"], camera["height_px"]]
        cfg = tmp_path / "serve.yaml"
        yaw_deg = math.degrees(math.atan2(y1 - y0, x1 - x0))
        cfg.write_text(
            f"room: office_1\ncamera: {{width_px: {self.image_wh[0]}, "
            f"height_px: {self.image_wh[1]}, fps: 10}}\n"
            f"start_xy_m: [{x0}, {y0}]\nstart_yaw_deg: {yaw_deg}\n"
        )
        self.http_port, self.zenoh_port = free_port(), free_port()
        args = ["sim", "serve", "--config", str(cfg), "--port", str(self.http_port)]
        args += ["--zenoh-listen", f"tcp/127.0.0.1:{self.zenoh_port}"]
        self.proc = subprocess.Popen(
            [sys.executable, "-c", CLI, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        endpoint = f"tcp/127.0.0.1:{self.zenoh_port}"
        self.session = open_session(ZenohConfig(connect=[endpoint], listen=[]))
        self.truths, self.lock = [], threading.Lock()
        self.sub = self.session.declare_subscriber("camservo/sim/truth", self._on_truth)
        deadline = time.monotonic() + 60
        while not self.truths and time.monotonic() < deadline and self.proc.poll() is None:
            time.sleep(0.1)

    def _on_truth(self, sample):
        with self.lock:
            self.truths.append((time.monotonic(), json.loads(sample.payload.to_bytes())))

    def run(self, *args, timeout=240):
        """A camservo command on this camera and robot, in its own process."""
        real = ["--camera", f"http://127.0.0.1:{self.http_port}/stream.mjpg"]
        real += ["--zenoh-connect", f"tcp/127.0.0.1:{self.zenoh_port}"]
        return subprocess.run(
            [sys.executable, "-c", CLI, *args, *real],
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def poses(self, since=0.0):
        with self.lock:
            return [(d["x_m"], d["y_m"], d["yaw_rad"]) for t, d in self.truths if t > since]

    def close(self):
        self.sub.undeclare()
        self.session.close()
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def served(demo, tmp_path):
    sim = Served(demo[0], tmp_path)
    try:
        assert sim.truths, "the simulator did not start serving"
        yield sim
    finally:
        sim.close()


def assert_stopped_after(served, t_end):
    # The sim's own lag, then standing still over 8 poses at least: the simulator
    # publishes 10 a second, and fewer on a loaded machine.
    time.sleep(1.5)
    deadline = time.monotonic() + 15.0
    while len(served.poses(since=t_end + 0.6)) < 8 and time.monotonic() < deadline:
        time.sleep(0.1)
    after = served.poses(since=t_end + 0.6)
    assert len(after) >= 8
    assert math.dist(after[0][:2], after[-1][:2]) < 0.02
    assert abs(after[-1][2] - after[0][2]) < 0.02


def test_wander_drives_the_served_simulator_over_loopback(demo, served, tmp_path):
    root = tmp_path / "deploy"
    shutil.copytree(demo[0], root, ignore=shutil.ignore_patterns("recording", "orient"))
    out = served.run("wander", "-d", str(root), "--minutes", "0.4")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    t_end = time.monotonic()
    start, *_, end = served.poses()
    assert math.dist(start[:2], end[:2]) > 0.3  # it drove
    with Recording(root / "wander" / "recording") as rec:
        seen = [box is not None for _, box, _ in rec.detections()]
    assert len(seen) > 50 and sum(seen) / len(seen) > 0.8
    assert_stopped_after(served, t_end)


def test_follow_drives_the_served_simulator_over_loopback(demo, served, tmp_path):
    root = tmp_path / "deploy"
    shutil.copytree(demo[0], root, ignore=shutil.ignore_patterns("recording"))
    cfg = yaml.safe_load((root / "deployment.yaml").read_text())
    cfg.setdefault("safety", {})["min_heading_confidence"] = 0.0
    (root / "deployment.yaml").write_text(yaml.safe_dump(cfg))
    out = served.run("follow", "-d", str(root), "--max-seconds", "25")
    # 3: stopped before the last corner (here --max-seconds passing), the robot stopped.
    assert out.returncode in (0, 3), out.stdout[-3000:] + out.stderr[-3000:]
    assert "reached the last corner" in out.stdout or "stopped:" in out.stdout, out.stdout
    t_end = time.monotonic()
    poses = served.poses()
    moved = max(math.dist(poses[0][:2], p[:2]) for p in poses)
    turned = max(abs(math.remainder(p[2] - poses[0][2], math.tau)) for p in poses)
    assert moved > 0.05 or turned > 0.2  # its commands reached the robot
    with Recording(root / "follow" / "recording") as rec:
        assert len(rec) > 20 and rec.commands()[-1][1].is_zero
    assert_stopped_after(served, t_end)


def test_spin_drives_the_served_simulator_over_loopback(served, tmp_path):
    root = tmp_path / "spin"
    root.mkdir()
    (root / "deployment.yaml").write_text("spin: {places: 2, turns: 1, settle_s: 0.3}\n")
    out = served.run("spin", "-d", str(root), "--spin-seconds", "4.2")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    t_end = time.monotonic()
    session = json.loads((root / "spin" / "recording" / "spins.json").read_text())
    assert len(session["spins"]) == 2 and session["image_wh"] == served.image_wh
    yaws = [p[2] for p in served.poses()]
    turned = sum(abs(math.remainder(b - a, math.tau)) for a, b in itertools.pairwise(yaws))
    assert turned > 1.5 * math.pi  # two spins of about a turn each reached the robot
    assert_stopped_after(served, t_end)

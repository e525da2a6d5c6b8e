"""The command line, run as a user runs it: a separate process, output and exit code."""

import signal
import subprocess
import sys
import time

import cv2
import pytest

from camservo.io.recording import Recording
from camservo.types import Twist


def camservo(*args, cwd=None):
    code = "from camservo.cli.main import main; main()"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120, cwd=cwd
    )


def test_rooms_lists_rooms_and_robots():
    out = camservo("sim", "rooms")
    assert out.returncode == 0, out.stderr
    for name in (
        "office_1",
        "workshop",
        "empty_room",
        "meeting_room",
        "office_2",
        "turtlebot2",
        "husky",
    ):
        assert name in out.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--room", "garage"], "room 'garage' does not exist"),
        (["--robot", "/no/such/robot.urdf"], "robot URDF '/no/such/robot.urdf' does not exist"),
        (["--robot", "r2d2"], "neither a built-in robot"),
        (
            ["--out", "/no/such/folder/x.png"],
            "folder '/no/such/folder' for the snapshot does not exist",
        ),
        (["--config", "/no/such.yaml"], "config '/no/such.yaml' does not exist"),
    ],
)
def test_user_errors_are_one_line_without_traceback(tmp_path, args, message):
    if "--out" not in args:
        args = [*args, "--out", str(tmp_path / "x.png")]
    out = camservo("sim", "snapshot", *args)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    assert message in lines[0]


def test_snapshot_writes_a_png(tmp_path):
    out = camservo(
        "sim",
        "snapshot",
        "--room",
        "empty_room",
        "--robot",
        "husky",
        "--out",
        str(tmp_path / "s.png"),
    )
    assert out.returncode == 0, out.stderr
    assert cv2.imread(str(tmp_path / "s.png")).shape == (480, 640, 3)


def test_record_writes_a_bag_with_its_config(tmp_path):
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("camera: {width_px: 96, height_px: 72, fps: 10}\nactors: false\n")
    bag = tmp_path / "bag"
    out = camservo(
        "sim",
        "record",
        "--config",
        str(cfg),
        "--seconds",
        "1",
        "--drive",
        "square",
        "--out",
        str(bag),
    )
    assert out.returncode == 0, out.stderr
    assert "10 frames" in out.stdout
    assert (bag / "sim_config.yaml").is_file()
    with Recording(bag) as rec:
        assert len(rec) == 10
        assert rec.frame(0).image_bgr.shape == (72, 96, 3)


def test_record_refuses_an_unknown_drive(tmp_path):
    out = camservo(
        "sim", "record", "--drive", "zigzag", "--seconds", "1", "--out", str(tmp_path / "b")
    )
    assert out.returncode == 2
    assert "drive script 'zigzag' does not exist" in out.stderr
    assert not (tmp_path / "b").exists()


def test_ctrl_c_stops_the_robot_and_keeps_the_recording(tmp_path):
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("camera: {width_px: 64, height_px: 48, fps: 10}\nactors: false\n")
    bag = tmp_path / "bag"
    code = "from camservo.cli.main import main; main()"
    args = ["sim", "record", "--config", str(cfg), "--seconds", "100000", "--drive", "square"]
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args, "--out", str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until frames are being written (the first flush writes the bag file).
    deadline = time.monotonic() + 60
    while not list(bag.glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "interrupted, kept" in stdout
    with Recording(bag) as rec:
        assert len(rec) > 5
        assert rec.commands()[-1][1] == Twist(0.0, 0.0)
        assert any(not twist.is_zero for _, twist in rec.commands())
    assert (bag / "sim_config.yaml").is_file()


def test_a_urdf_that_does_not_parse_is_one_line(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    out = camservo("sim", "snapshot", "--robot", str(bad), "--out", str(tmp_path / "x.png"))
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "could not be loaded" in lines[0], out.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["label", "spins", "-d", "{tmp}/nowhere"],
            "deployment folder '{tmp}/nowhere' does not exist",
        ),
        (
            ["label", "spins", "-d", "{tmp}"],
            "spin/recording' does not exist; run `camservo spin` first",
        ),
        (
            ["train", "detector", "-d", "{tmp}"],
            "labels.json' does not exist; run `camservo label spins`",
        ),
    ],
)
def test_deployment_steps_name_the_missing_step(tmp_path, args, message):
    out = camservo(*(a.format(tmp=tmp_path) for a in args))
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message.format(tmp=tmp_path) in lines[0], out.stderr

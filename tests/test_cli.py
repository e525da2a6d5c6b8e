"""The command line, run as a user runs it: a separate process, output and exit code."""

import subprocess
import sys

import cv2
import pytest

from camservo.io.recording import Recording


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

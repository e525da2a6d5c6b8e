"""`camservo track` end to end on a tiny file with a stand-in perception; `follow` on
footage refuses in one line before anything moves; a video that ends mid-step stops it
in one line with the robot stopped."""

import csv
import json

import cv2
import numpy as np
import pytest

from camservo.cli.events import Settings
from camservo.cli.main import run
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.run import run_follow
from camservo.errors import CamservoError
from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.types import Box, RobotPose
from control.fakes import TopDownWorld, WorldPerception, WorldRobot

W, H = 80, 60


@pytest.fixture(autouse=True)
def _fresh_settings():
    yield
    Settings.events, Settings.json, Settings.quiet, Settings.verbose = "rich", False, False, False


class StandIn:
    def reset(self):
        pass

    def observe(self, frame):
        if frame.index % 2:
            return None
        return RobotPose(20.0, 20.0, 0.5, Box(10.0, 10.0, 30.0, 30.0), frame.t_s, 0.9, 0.8)


def stand_in(deploy):
    """The --perception hook: 'test_track_cli:stand_in'."""
    return StandIn()


def write_video(path, n, size=(W, H)):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, size)
    for i in range(n):
        out.write(np.full((size[1], size[0], 3), 10 * i, np.uint8))
    out.release()
    return path


def test_track_runs_end_to_end_on_a_tiny_file(tmp_path, capsys):
    (tmp_path / "dep").mkdir()
    video = write_video(tmp_path / "clip.mp4", 6)
    args = ["--json", "track", "-d", str(tmp_path / "dep"), str(video)]
    args += ["--perception", "test_track_cli:stand_in", "--out", str(tmp_path / "poses")]
    assert run(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    figures = summary["figures"]
    assert summary["step"] == "track" and figures["frames"] == 6 and figures["dropped"] == 0
    with (tmp_path / "poses.csv").open() as f:
        assert [r["found"] for r in csv.DictReader(f)] == ["1", "0"] * 3
    assert (tmp_path / "poses" / "poses.mcap").is_file()


def test_track_writes_under_the_deployment_by_default_and_numbers_a_second_run(tmp_path):
    (tmp_path / "dep").mkdir()
    video = write_video(tmp_path / "clip.mp4", 2)
    args = ["track", "-d", str(tmp_path / "dep"), str(video), "--perception"]
    args += ["test_track_cli:stand_in"]
    assert run(args) == 0 and run(args) == 0
    assert (tmp_path / "dep" / "track" / "clip.csv").is_file()
    assert (tmp_path / "dep" / "track" / "clip_2" / "clip_2.mcap").is_file()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--topic", "/image_raw"], "a topic ('/image_raw') is for a bag"),
        (["--max-frames", "0"], "--max-frames"),
    ],
)
def test_track_s_refusals_are_one_line(tmp_path, capsys, extra, match):
    (tmp_path / "dep").mkdir()
    video = write_video(tmp_path / "clip.mp4", 2)
    assert run(["track", "-d", str(tmp_path / "dep"), str(video), *extra]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and match in err[0]


def footage(tmp_path, kind):
    if kind == "video":
        return str(write_video(tmp_path / "clip.mp4", 3))
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "0.png"), np.zeros((H, W, 3), np.uint8))
    return str(folder)


@pytest.mark.parametrize("kind", ["video", "images"])
def test_follow_on_footage_refuses_in_one_line_before_moving(tmp_path, capsys, kind, monkeypatch):
    from camservo.deploy import devices

    opened = []
    monkeypatch.setattr(devices, "open_devices", lambda *a, **k: opened.append(1))
    (tmp_path / "dep").mkdir()
    source = footage(tmp_path, kind)
    assert run(["follow", "-d", str(tmp_path / "dep"), "--camera", source]) == 2
    captured = capsys.readouterr()
    err = [line for line in (captured.err + captured.out).splitlines() if line.strip()]
    assert len(err) == 1 and "is footage" in err[0] and "use camservo track" in err[0]
    assert opened == []  # no devices opened, nothing moved
    assert not (tmp_path / "dep" / "deployment.yaml").exists()  # nor written back


def test_follow_refuses_the_deployment_s_own_camera_when_it_is_a_file(tmp_path, capsys):
    dep = tmp_path / "dep"
    dep.mkdir()
    video = write_video(tmp_path / "clip.mp4", 2)
    (dep / "deployment.yaml").write_text(f"devices: {{kind: real, camera: {{source: {video}}}}}\n")
    assert run(["follow", "-d", str(dep)]) == 2
    assert "use camservo track" in capsys.readouterr().err


def test_a_video_that_ends_during_a_step_is_one_line_with_the_robot_stopped(tmp_path):
    video = write_video(tmp_path / "camera.mp4", 8, size=(400, 400))
    world = TopDownWorld()
    robot = WorldRobot(world)
    path = ImagePath(image_wh=(400, 400), corners_px=[(50, 200), (300, 200), (300, 60)])
    follower = PathFollower(path, FollowerConfig(), reference_size_px=30.0)
    with (
        OpenCvCamera(CameraConfig(source=str(video), realtime_file=False)) as camera,
        pytest.raises(CamservoError) as err,
    ):
        run_follow(camera, robot, WorldPerception(world), follower, SafetyConfig())
    assert "camera.mp4' ended after 8 frames" in str(err.value) and "\n" not in str(err.value)
    assert any(not c.is_zero for _, c in world.sent)  # it was moving
    assert world.sent[-1][1].is_zero

"""Tracks of several robots with Ultralytics' ByteTrack, on the simulator's true boxes."""

import math

import pytest

from camservo.detect.detector import Detection
from camservo.errors import CamservoError
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.sim.config import CameraConfig, OtherRobotConfig
from camservo.types import Box, Twist

FPS = 10.0
CAMERA = CameraConfig(width_px=320, height_px=240, fps=FPS)


def true_detections(render, hidden=()):
    """The true boxes as a perfect detector's, in the order of the robots' names."""
    return {
        name: Detection(t.box, 0.9)
        for name, t in render.truths.items()
        if t.box is not None and name not in hidden
    }


def run(sim, tracker, seconds, hidden=()):
    """name -> the track ids its box got, frame by frame."""
    ids = {name: [] for name in sim.robot_names}
    for _ in range(round(seconds * FPS)):
        _, render = sim.capture()
        named = true_detections(render, hidden)
        tracks = tracker.update(list(named.values()))
        by_detection = {t.detection: t.track_id for t in tracks}
        for i, name in enumerate(named):
            ids[name].append(by_detection.get(i))
    return ids


@pytest.fixture
def three(make_sim):
    others = [
        OtherRobotConfig(name="robot2", start_xy_m=(2.0, 4.5), start_yaw_deg=0.0),
        OtherRobotConfig(name="robot3", start_xy_m=(3.0, 2.5), start_yaw_deg=180.0),
    ]
    sim = make_sim(
        room="office_1",
        actors=False,
        camera=CAMERA,
        start_xy_m=(5.0, 4.5),
        start_yaw_deg=90.0,
        others=others,
    )
    for name, twist in (("robot1", Twist(0.2, 0.3)), ("robot2", Twist(0.3, 0.0))):
        sim.command(twist, name)
    sim.command(Twist(0.0, 1.0), "robot3")
    return sim


def test_each_robot_keeps_one_track_id_while_apart(three):
    tracker = MultiRobotTracker(TrackerConfig(), FPS)
    ids = run(three, tracker, 4.0)
    for name, seen in ids.items():
        assert None not in seen[2:], name  # tracked on every frame once confirmed
        assert len(set(seen[2:])) == 1, (name, seen)
    assert len({seen[-1] for seen in ids.values()}) == 3  # three robots, three ids


def test_a_robot_unseen_for_a_second_picks_its_track_up_again(three):
    tracker = MultiRobotTracker(TrackerConfig(lost_s=3.0), FPS)
    before = run(three, tracker, 2.0)
    run(three, tracker, 1.0, hidden=("robot2",))
    after = run(three, tracker, 1.0)
    for name in three.robot_names:
        assert after[name][-1] == before[name][-1], name


def test_a_track_lost_longer_than_lost_s_comes_back_under_a_new_id(three):
    tracker = MultiRobotTracker(TrackerConfig(lost_s=0.5), FPS)
    before = run(three, tracker, 2.0)
    run(three, tracker, 1.5, hidden=("robot2",))
    after = run(three, tracker, 1.0)
    assert after["robot2"][-1] not in (None, before["robot2"][-1])
    assert after["robot1"][-1] == before["robot1"][-1]


def test_the_track_carries_the_detectors_own_box():
    tracker = MultiRobotTracker(TrackerConfig(), FPS)
    box = Box(10.0, 20.0, 40.0, 60.0)
    (track,) = tracker.update([Detection(box, 0.8)])
    assert (track.box, track.detection, track.score) == (box, 0, pytest.approx(0.8))
    assert tracker.update([]) == []


@pytest.mark.parametrize("fps", [0.0, -1.0, math.nan, math.inf])
def test_a_frame_rate_that_is_no_rate_is_one_line(fps):
    with pytest.raises(CamservoError, match="fps must be a positive number"):
        MultiRobotTracker(TrackerConfig(), fps)


def test_low_score_must_be_below_high_score():
    with pytest.raises(ValueError, match=r"low_score \(0.3\) must be below high_score \(0.25\)"):
        TrackerConfig(low_score=0.3)

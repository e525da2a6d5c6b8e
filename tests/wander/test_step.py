"""The wander step on any camera and robot: its inputs, checked before the robot moves."""

import multiprocessing
import time

import pytest

from camservo.config import write_json
from camservo.detect.detector import Detection, Detector
from camservo.errors import CamservoError
from camservo.events import Progress
from camservo.io.devices import Devices, TimedOperator
from camservo.orient.config import (
    LiveTrainConfig,
    OrientLabelConfig,
    OrientNetConfig,
    OrientTrainConfig,
)
from camservo.orient.live import HeadingTraining
from camservo.paths import DeploymentPaths
from camservo.wander.controller import WanderConfig
from camservo.wander.geofence import Geofence
from camservo.wander.step import wander
from control.fakes import StuckStream, TopDownWorld, WorldCamera, WorldRobot
from wander.kit import ROTATION

FENCE = Geofence(image_wh=(400, 400), polygon_px=[(10, 10), (390, 10), (390, 390), (10, 390)])


class WorldDetector(Detector):
    def __init__(self, world):
        self.world = world

    def detect(self, frame):
        return [Detection(self.world.pose().box, 0.9)]


def wander_on(tmp_path, image_wh, fence=FENCE, world=None, camera=None, others=None):
    deploy = DeploymentPaths(tmp_path)
    write_json(ROTATION, deploy.rotation_calibration)
    if fence is not None:
        write_json(fence, deploy.geofence)
    world = world or TopDownWorld(u=200.0, v=200.0)
    camera = camera or WorldCamera(world, image_wh=image_wh)
    devices = Devices(camera, WorldRobot(world), TimedOperator(1), others=others or {})
    summary = wander(deploy, devices, WanderConfig(minutes=0.1), detector=WorldDetector(world))
    return summary, world


def test_wanders_for_its_minutes_and_leaves_the_robot_stopped(tmp_path):
    summary, world = wander_on(tmp_path, (400, 400))
    assert summary.seconds == pytest.approx(6.0, abs=0.2) and summary.detected_share == 1.0
    assert any(not twist.is_zero for _, twist in world.sent) and world.cmd.is_zero


def test_a_stuck_stream_stops_the_wander_until_pictures_change(tmp_path):
    world = TopDownWorld(u=200.0, v=200.0)
    summary, world = wander_on(tmp_path, (400, 400), world=world, camera=StuckStream(world))
    blind_s = WanderConfig().blind_timeout_s
    during = [twist for t, twist in world.sent if 3.0 + blind_s + 0.15 <= t < 4.5]
    assert during and all(twist.is_zero for twist in during)
    assert any(not twist.is_zero for t, twist in world.sent if t > 4.6)  # and it went on
    assert summary.frozen_stops >= 1


def test_a_geofence_drawn_on_another_picture_is_refused_before_the_robot_moves(tmp_path):
    world = TopDownWorld(u=200.0, v=200.0)
    with pytest.raises(CamservoError, match="drawn on a 400x400 picture; the camera's is 640x480"):
        wander_on(tmp_path, (640, 480), world=world)
    assert world.sent and all(twist.is_zero for _, twist in world.sent)


def test_without_a_geofence_a_person_is_told_to_draw_one(tmp_path):
    with pytest.raises(CamservoError, match=r"geofence.json' does not exist; run `drawing"):
        wander_on(tmp_path, (400, 400), fence=None)


def test_several_robots_are_refused_before_any_moves(tmp_path):
    """The wander cannot tell its robot's box from a standing one's: it refuses, in one
    line naming them, rather than drive one robot on the other's box."""
    world, other = TopDownWorld(u=200.0, v=200.0), TopDownWorld(u=100.0, v=100.0)
    refused = r"^wander drives one robot, but the devices have 2 \(robot1, robot2\)"
    with pytest.raises(CamservoError, match=refused):
        wander_on(tmp_path, (400, 400), world=world, others={"robot2": WorldRobot(other)})
    for w in (world, other):
        assert all(twist.is_zero for _, twist in w.sent)


class PacedCamera(WorldCamera):
    """The fake world's frames, 10 ms apart in real time: the 30-minute limit is 3 minutes
    away, time enough for the trainer's first rounds on a loaded machine."""

    def read_within(self, timeout_s):
        time.sleep(0.01)
        return super().read_within(timeout_s)


@pytest.mark.slow
def test_the_wander_ends_once_the_background_heading_network_stops_improving(tmp_path):
    deploy = DeploymentPaths(tmp_path)
    write_json(ROTATION, deploy.rotation_calibration)
    write_json(FENCE, deploy.geofence)
    world = TopDownWorld(u=200.0, v=200.0)
    camera = PacedCamera(world, max_frames=100000, image_wh=(400, 400))
    devices = Devices(camera, WorldRobot(world), TimedOperator(1))
    heading = HeadingTraining(
        OrientTrainConfig(net=OrientNetConfig(crop_px=32), feature_copies=2, workers=0),
        OrientLabelConfig(min_move_px=2.0),
        # No round can fall 180 degrees below the first: it has stopped after two.
        LiveTrainConfig(round_s=5.0, patience_rounds=1, min_gain_deg=180.0, min_minutes=0.0),
    )
    events = []
    summary = wander(
        deploy,
        devices,
        WanderConfig(minutes=30.0, learn_heading=True),
        events.append,
        detector=WorldDetector(world),
        heading=heading,
    )
    assert summary.heading_learned and summary.seconds < 30 * 60.0
    assert summary.heading_val_median_deg is not None
    assert any(isinstance(e, Progress) and "heading network" in e.what for e in events)
    assert world.cmd.is_zero  # stopped
    assert not [p for p in multiprocessing.active_children() if "heading" in p.name]
    assert (deploy.orient_dir / "live" / "orientation.pt").is_file()

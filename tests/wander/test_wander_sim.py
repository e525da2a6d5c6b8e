"""The wander step in the simulator, with a detector that reads the true box.

The stand-in detector is test code (it reads ground truth); the step, the controller and
the loop are what run with the trained detector in a deployment. The simulated operator
draws the geofence.
"""

import math

import numpy as np
import pytest

from camservo.config import write_json
from camservo.detect.detector import Detection, Detector
from camservo.events import Result
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.devices import SimCamera, open_sim_devices
from camservo.wander.controller import WanderConfig
from camservo.wander.step import wander
from wander.kit import ROTATION


class TruthDetector(Detector):
    """The true box; none at all from blind_from_s to blind_to_s; from latch_s on, the
    box of that moment for ever, like a false box the detector latched on to."""

    def __init__(self, camera: SimCamera, blind_from_s=None, blind_to_s=None, latch_s=None):
        self.camera, self.blind, self.latch_s = camera, (blind_from_s, blind_to_s), latch_s
        self.latched = None

    def detect(self, frame):
        truth = self.camera.last_truth_for_evaluation
        lo, hi = self.blind
        if self.latch_s is not None and frame.t_s >= self.latch_s:
            self.latched = self.latched or truth.box
            return [Detection(self.latched, 0.55)]
        if truth.box is None or (lo is not None and lo <= frame.t_s < hi):
            return []
        return [Detection(truth.box, 0.9)]


def wander_in(room, seconds, tmp_path, blind=(None, None), latch_s=None, events=None):
    cfg = SimConfig(
        room=room, actors=False, camera=CameraConfig(width_px=320, height_px=240, fps=10)
    )
    deploy = DeploymentPaths(tmp_path)
    write_json(ROTATION, deploy.rotation_calibration)
    with open_sim_devices(cfg) as devices:
        detector = TruthDetector(devices.camera, *blind, latch_s=latch_s)
        options = WanderConfig(seed=1, minutes=seconds / 60.0)
        summary = wander(deploy, devices, options, events or (lambda e: None), detector)
        area = devices.sim.room.drive_area
    return summary, area, deploy.wander_recording


@pytest.mark.slow
def test_wandering_stays_inside_the_drawn_fence(tmp_path):
    events = []
    summary, area, recording = wander_in("empty_room", 90.0, tmp_path, events=events.append)
    assert summary.turns >= 3 and summary.detected_share == 1.0
    assert isinstance(events[-1], Result) and events[-1].figures["turns"] == summary.turns
    x_lo, y_lo, x_hi, y_hi = area
    with Recording(recording) as rec:
        truths = rec.truths()
        commands = rec.commands()
    xy = np.array([(t.x_m, t.y_m) for t in truths])
    outside_m = np.maximum.reduce(
        [x_lo - xy[:, 0], xy[:, 0] - x_hi, y_lo - xy[:, 1], xy[:, 1] - y_hi, 0 * xy[:, 0]]
    )
    assert outside_m.max() < 0.35  # never more than the robot's own size out
    assert commands[-1][1].is_zero
    travelled = np.sum(np.hypot(*np.diff(xy, axis=0).T))
    assert travelled > 8.0  # it really wandered


@pytest.mark.slow
def test_no_detection_stops_the_robot_within_the_timeout(tmp_path):
    summary, _, recording = wander_in("empty_room", 12.0, tmp_path, blind=(5.0, 8.0))
    with Recording(recording) as rec:
        commands = rec.commands()
    # Commands from 5.0 + blind_timeout (0.5 s) until sight returns at 8.0 are all zero.
    blind = [tw for t, tw in commands if 5.0 + 0.5 + 1e-6 <= t < 8.0]
    assert blind and all(tw.is_zero for tw in blind)
    assert summary.blind_stops == 1
    assert any(not tw.is_zero for t, tw in commands if t > 8.0)
    assert math.isfinite(summary.seconds)


@pytest.mark.slow
def test_a_box_that_stands_still_while_the_robot_drives_stops_it(tmp_path):
    summary, _, recording = wander_in("empty_room", 14.0, tmp_path, latch_s=3.0)
    with Recording(recording) as rec:
        commands, truths = rec.commands(), rec.truths()
    # Latched at 3 s; at worst a 270 degree turn (3.3 s) and 2 s of driving before the stop.
    assert all(tw.is_zero for t, tw in commands if t > 9.0)
    assert summary.stall_stops == 1 and summary.blind_stops == 0
    late = np.array([(t.x_m, t.y_m) for t in truths if t.t_s > 10.0])
    assert np.ptp(late, axis=0).max() < 0.01  # standing still

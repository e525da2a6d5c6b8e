"""The trials' geometry, and following a taped track in the simulator on a perfect eye.

The stand-in perception reads ground truth (test code only): it checks the controller
against the simulator's lag, latency, slip and perspective, apart from the networks.
"""

import math

import numpy as np
import pytest

from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.detect.detector import Detection, Detector
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.rooms import get_room
from camservo.sim.trials import (
    ground_cross_track_m,
    path_from_taped_corners,
    run_trial,
    taped_track,
)
from camservo.sim.world import Simulation
from camservo.types import RobotPose


def test_taped_track_is_a_u_inside_the_area():
    corners = taped_track((0.0, 0.0, 4.0, 6.0), inset=0.25)
    assert corners == [(1.0, 1.5), (3.0, 1.5), (3.0, 4.5), (1.0, 4.5)]


def test_ground_cross_track_is_the_distance_to_the_nearest_segment():
    track = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]
    assert ground_cross_track_m(1.0, 0.3, track) == pytest.approx(0.3)
    assert ground_cross_track_m(2.4, 1.0, track) == pytest.approx(0.4)
    assert ground_cross_track_m(-1.0, 0.0, track) == pytest.approx(1.0)


class TruthDetector(Detector):
    def __init__(self, sim):
        self.sim = sim

    def detect(self, frame):
        truth = self.sim.render(frame.index).truth  # test code: the true box
        return [] if truth.box is None else [Detection(truth.box, 0.9)]


class TruthPerception:
    def __init__(self):
        self.camera = None

    def reset(self):
        pass

    def observe(self, frame):
        truth = self.camera.last_truth_for_evaluation
        if truth.box is None:
            return None
        u, v = truth.box.centre_px
        return RobotPose(u, v, truth.phi_image_rad, truth.box, frame.t_s, 0.9, 0.9)


@pytest.mark.slow
@pytest.mark.parametrize("compensate", [False, True])
def test_following_a_taped_track_on_a_perfect_eye(monkeypatch, compensate):
    import camservo.sim.trials as trials

    cfg = SimConfig(
        room="office_1", actors=False, camera=CameraConfig(width_px=320, height_px=240, fps=10)
    )
    corners = taped_track(get_room("office_1").drive_area)
    with Simulation(cfg) as sim:
        path = path_from_taped_corners(sim, TruthDetector(sim), corners, "centre")
    perception = TruthPerception()
    real_camera = trials.SimCamera

    def camera_seen_by_perception(sim):
        perception.camera = real_camera(sim)
        return perception.camera

    monkeypatch.setattr(trials, "SimCamera", camera_seen_by_perception)
    run = run_trial(
        cfg,
        perception,
        path,
        corners,
        FollowerConfig(compensate_projection=compensate),
        SafetyConfig(),
        math.radians(25),
    )
    assert run.summary.completed, run.summary
    assert run.end_error_m < 0.15
    assert np.max(run.xte_m) < 0.08, np.max(run.xte_m)  # measured 0.04-0.05 m

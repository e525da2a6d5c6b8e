"""The taped track's geometry, and the follow step on a taped track on a perfect eye.

The stand-in perception reads ground truth (test code only): it checks the controller
against the simulator's lag, latency, slip and perspective, apart from the networks.
"""

import json
import math

import numpy as np
import pytest

from camservo.config import write_json
from camservo.control.config import FollowerConfig
from camservo.control.step import FollowOptions, follow
from camservo.detect.detector import Detection, Detector
from camservo.events import Loop
from camservo.paths import DeploymentPaths
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.devices import open_sim_devices
from camservo.sim.operator import TAPED_CORNERS_FILE
from camservo.sim.rooms import get_room
from camservo.sim.tape import (
    TrackRun,
    ground_cross_track_m,
    path_from_taped_corners,
    taped_track,
)
from camservo.sim.trials import headings_seen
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
    def __init__(self, camera):
        self.camera = camera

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
def test_following_a_taped_track_on_a_perfect_eye(tmp_path, compensate):
    cfg = SimConfig(
        room="office_1", actors=False, camera=CameraConfig(width_px=320, height_px=240, fps=10)
    )
    deploy = DeploymentPaths(tmp_path)
    corners = taped_track(get_room("office_1").drive_area)
    options = FollowOptions(follow=FollowerConfig(compensate_projection=compensate), record=False)
    with open_sim_devices(cfg, start_yaw_offset_deg=25.0) as devices:
        sim, camera = devices.sim, devices.camera
        write_json(
            path_from_taped_corners(sim, camera, TruthDetector(sim), corners, "centre"),
            deploy.path_file,
        )
        (deploy.follow_dir / TAPED_CORNERS_FILE).write_text(json.dumps({"corners_m": corners}))
        summary = follow(deploy, devices, options, perception=TruthPerception(camera))
        run = devices.operator.last_run
    assert summary.completed, summary
    assert summary.measured["max_xte_m"] == pytest.approx(run.max_xte_m)
    assert run.end_error_m < 0.15
    assert np.max(run.xte_m) < 0.08, np.max(run.xte_m)  # measured 0.04-0.05 m


class SameBoxDetector(Detector):
    """A detector that took something else for the robot: the same box everywhere."""

    def detect(self, frame):
        from camservo.types import Box

        return [Detection(Box(100, 100, 120, 120), 0.9)]


def test_a_detector_that_sees_the_same_box_at_every_corner_gives_one_line(tmp_path):
    from camservo.errors import CamservoError

    cfg = SimConfig(
        room="empty_room", actors=False, camera=CameraConfig(width_px=160, height_px=120)
    )
    corners = taped_track(get_room("empty_room").drive_area)
    with open_sim_devices(cfg) as devices, pytest.raises(CamservoError, match="make no path"):
        path_from_taped_corners(devices.sim, devices.camera, SameBoxDetector(), corners, "centre")


def _loop(t_s, phi_rad, confidence, reason=None):
    return Loop(
        "follow", t_s, t_s, None, None, None, phi_rad, confidence, 0.1, 0.0, "follow", reason
    )


def test_a_flip_counts_as_acted_on_only_when_the_controller_steered_by_it():
    t_s = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    truth = np.zeros(5)
    track = TrackRun(t_s, np.zeros((5, 2)), np.zeros(5), 0.0, truth, np.array([1, 1, 0.2, 0.2, 1]))
    loops = [
        _loop(0.0, 0.1, 0.9),  # right and acted on
        _loop(0.1, math.pi, 0.9),  # a confident flip, steered by: acted on
        _loop(0.2, math.pi, 0.3),  # a flip too unsure to steer by
        _loop(0.3, -3.0, 0.9, reason="robot lost: ..."),  # the loop was standing still
        _loop(0.4, 1.7, 0.9),  # 97 degrees off, steered by
    ]
    seen = headings_seen(loops, track, min_confidence=0.5)
    assert seen.acted.tolist() == [True, True, False, False, True]
    assert seen.flips_acted == 2
    assert seen.visible_fraction.tolist() == [1, 1, 0.2, 0.2, 1]
    assert seen.error_rad[0] == pytest.approx(0.1) and seen.error_rad[3] == pytest.approx(3.0)

"""TrackLook: the tracks of a frame's boxes, each with its heading and its confidence."""

import numpy as np

from camservo.detect.detector import Detection, Detector
from camservo.fleet.look import TrackLook
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.types import Box, Frame

BOXES = [Box(10.0, 10.0, 40.0, 40.0), Box(100.0, 50.0, 130.0, 80.0)]


class Fixed(Detector):
    def detect(self, frame):
        return [Detection(b, 0.9) for b in BOXES]


class Headings:
    """The first box is seen sure at 1.0 rad, the second unsure at 2.0."""

    def estimate_batch(self, frame, boxes):
        return [(1.0, 0.9) if b == BOXES[0] else (2.0, 0.1) for b in boxes]


def frame(k):
    return Frame(np.zeros((120, 160, 3), np.uint8), 0.1 * k, k)


def test_each_track_has_its_heading_and_confidence():
    look = TrackLook(Fixed(), MultiRobotTracker(TrackerConfig(), 10.0), Headings())
    seen = look(frame(0))
    by_box = {s.box: (s.phi_rad, s.confidence) for s in seen.values()}
    assert by_box == {BOXES[0]: (1.0, 0.9), BOXES[1]: (2.0, 0.1)}
    assert set(look(frame(1))) == set(seen)  # the same tracks on the next frame


def test_without_a_heading_network_the_boxes_alone():
    look = TrackLook(Fixed(), MultiRobotTracker(TrackerConfig(), 10.0))
    assert all(s.phi_rad is None for s in look(frame(0)).values())

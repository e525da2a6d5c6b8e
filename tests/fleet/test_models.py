"""Robots of several models in one picture: the detector's class names each box's model,
only a track of a robot's model can answer its probe, and each model's own heading
network serves its robots."""

import numpy as np
import pytest

from camservo.detect.detector import Detection, Detector
from camservo.errors import CamservoError
from camservo.fleet.config import IdentifyConfig
from camservo.fleet.identify import Seen, identify
from camservo.fleet.look import TrackLook
from camservo.fleet.step import FleetFollowOptions, follow_fleet
from camservo.io.base import FrameSource, RobotLink
from camservo.io.devices import Devices, TimedOperator
from camservo.paths import DeploymentPaths
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.types import STOP, Box, Frame

CFG = IdentifyConfig()
WIDE, NARROW = Box(10.0, 10.0, 50.0, 40.0), Box(100.0, 50.0, 116.0, 80.0)


class Clock(FrameSource):
    """Blank frames at 10 a second of its own time."""

    def __init__(self):
        self.k = 0

    def read(self):
        self.k += 1
        return Frame(np.zeros((120, 160, 3), np.uint8), 0.1 * self.k, self.k)

    def read_within(self, timeout_s):
        return self.read()

    def now_s(self):
        return 0.1 * self.k


class Link(RobotLink):
    def __init__(self):
        self.sent = []

    def send(self, twist, why="send"):
        self.sent.append(twist)
        return twist


class BothMove:
    """Two tracks that change alike whoever is probed (a person pushing both, say): only
    their models tell them apart."""

    def __init__(self, models):
        self.models, self.k = models, 0

    def __call__(self, frame):
        self.k += 1
        shift = 0.0 if self.k <= 3 else 12.0  # both move once the probe turns
        return {
            track: Seen(Box(b.u1 + shift, b.v1, b.u2 + shift, b.v2), model=model)
            for track, (b, model) in enumerate(zip((WIDE, NARROW), self.models, strict=True))
        }


def test_only_a_track_of_the_robots_model_can_answer_its_probe():
    links = {"big": Link(), "small": Link()}
    found = identify(
        Clock(),
        BothMove(("wide", "narrow")),
        links,
        CFG,
        names=["small"],
        models={"big": "wide", "small": "narrow"},
    )
    assert found.tracks == {"small": 1}
    # without models both tracks answered alike: which is it? neither
    found = identify(Clock(), BothMove((None, None)), links, CFG, names=["small"])
    assert found.tracks == {} and found.unidentified == ["small"]
    assert all(link.sent[-1] == STOP for link in links.values())


class TwoModels(Detector):
    def detect(self, frame):
        return [Detection(WIDE, 0.9, 0), Detection(NARROW, 0.8, 1)]

    @property
    def class_names(self):
        return ("wide", "narrow")


class Network:
    """A heading network that sees every box at one heading of its own."""

    def __init__(self, phi_rad):
        self.phi_rad, self.boxes = phi_rad, []

    def estimate_batch(self, frame, boxes):
        self.boxes += boxes
        return [(self.phi_rad, 0.9) for _ in boxes]


def test_each_models_heading_network_serves_its_own_tracks():
    own, narrow = Network(1.0), Network(2.0)
    look = TrackLook(TwoModels(), MultiRobotTracker(TrackerConfig(), 10.0), own, {"narrow": narrow})
    seen = {s.box: (s.model, s.phi_rad) for s in look(Clock().read()).values()}
    assert seen == {WIDE: ("wide", 1.0), NARROW: ("narrow", 2.0)}
    assert own.boxes == [WIDE] and narrow.boxes == [NARROW]


def test_a_detector_of_one_class_names_no_model():
    class One(Detector):
        def detect(self, frame):
            return [Detection(WIDE, 0.9)]

    look = TrackLook(One(), MultiRobotTracker(TrackerConfig(), 10.0), Network(1.0))
    assert [s.model for s in look(Clock().read()).values()] == [None]
    with pytest.raises(CamservoError, match=r"a heading network for 'narrow'.*train the detector"):
        TrackLook(One(), MultiRobotTracker(TrackerConfig(), 10.0), None, {"narrow": Network(1.0)})


def test_a_robot_of_a_model_the_detector_never_learned_is_refused(tmp_path):
    look = TrackLook(TwoModels(), MultiRobotTracker(TrackerConfig(), 10.0))
    devices = Devices(
        Clock(),
        Link(),
        TimedOperator(1.0),
        "robot1",
        {"robot2": Link()},
        models={"robot1": "wide", "robot2": "husky"},
    )
    with pytest.raises(CamservoError, match="robot2's model 'husky' is not one the detector"):
        follow_fleet(DeploymentPaths(tmp_path), devices, {}, FleetFollowOptions(), look)


def test_a_robot_whose_track_shows_another_model_gets_no_pose_and_is_lost_in_time():
    from camservo.control.config import SafetyConfig
    from camservo.control.safety import CommandLimiter
    from camservo.fleet.config import FleetConfig
    from camservo.fleet.run import FleetRobot, _lose_identities, _Member, _poses

    cfg = FleetConfig()
    task = type("Idle", (), {"limits": lambda self: (0.3, 1.0)})()
    m = _Member(
        FleetRobot("robot1", Link(), task, "wide"), CommandLimiter(SafetyConfig(), 0.3, 1.0)
    )
    m.track_id, m.last_seen_s = 1, 0.0
    assert set(_poses([m], {1: Seen(WIDE, model="wide")}, 0.1)) == {"robot1"}
    swapped = {1: Seen(NARROW, model="narrow")}  # the tracker took the other robot's box
    assert _poses([m], swapped, 0.2) == {}
    _lose_identities([m], swapped, 0.5 * cfg.lost_s, cfg)
    assert m.track_id == 1  # a class that flickers for a frame or two is not a swap
    _lose_identities([m], swapped, 1.5 * cfg.lost_s, cfg)
    assert m.track_id is None  # identified again, by a probe, among tracks of its model

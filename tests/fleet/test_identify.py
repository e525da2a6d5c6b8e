"""Active identification in the simulator: each robot is asked to turn, and the track
that answers is that robot. The eye here is perfect (the true boxes and headings, test
code only), so these tests check the probing and the decision, not a detector."""

import math

import pytest

from camservo.fleet.config import IdentifyConfig
from camservo.fleet.identify import Seen, answer, identify, response
from camservo.interrupt import StopRequest
from camservo.io.base import RobotLink
from camservo.sim.config import CameraConfig, OtherRobotConfig
from camservo.sim.devices import SimCamera, SimRobot
from camservo.types import STOP, Box, Twist
from fleetkit import TruthLook

FPS = 10.0
CFG = IdentifyConfig()


class Recording(RobotLink):
    """A robot link that keeps what it was sent, and passes it on (or drops it: dead)."""

    def __init__(self, inner, dead=False):
        self.inner, self.dead, self.sent = inner, dead, []

    def send(self, twist, why="send"):
        self.sent.append(twist)
        return twist if self.dead else self.inner.send(twist, why)

    def stop(self):
        return self.send(STOP, "stop")


def fleet(make_sim, robot="turtlebot2"):
    others = [
        OtherRobotConfig(name="robot2", robot=robot, start_xy_m=(2.0, 4.5), start_yaw_deg=0.0),
        OtherRobotConfig(name="robot3", robot=robot, start_xy_m=(3.5, 2.8), start_yaw_deg=-60.0),
    ]
    return make_sim(
        room="office_1",
        robot=robot,
        actors=False,
        camera=CameraConfig(width_px=320, height_px=240, fps=FPS),
        start_xy_m=(5.0, 4.5),
        start_yaw_deg=90.0,
        others=others,
    )


def links_of(sim, dead=()):
    return {n: Recording(SimRobot(sim, n), dead=n in dead) for n in sim.robot_names}


def assert_each_track_is_its_robot(found, looker, eye):
    """The track each robot got shows that robot's own true box in the last frame."""
    for name, track_id in found.tracks.items():
        assert looker.truth_of_track[track_id] == (name, eye.last_truths_for_evaluation[name]), name


@pytest.mark.slow
def test_identical_robots_are_told_apart_by_their_turning_headings(make_sim):
    sim = fleet(make_sim)
    eye = SimCamera(sim)
    looker = TruthLook(eye)
    links = links_of(sim)
    found = identify(eye, looker, links, CFG)
    assert sorted(found.tracks) == ["robot1", "robot2", "robot3"] and not found.unidentified
    assert len(set(found.tracks.values())) == 3
    assert_each_track_is_its_robot(found, looker, eye)
    for name, link in links.items():  # turned a little, left, and stopped
        assert link.sent[-1] == STOP
        yaw = {"robot1": 90.0, "robot2": 0.0, "robot3": -60.0}[name]
        turned = sim.body(name).state.yaw_rad - math.radians(yaw)
        assert 0.5 * CFG.turn_rad < turned < 1.2 * CFG.turn_rad, name  # at 10 fps, with lag


@pytest.mark.slow
def test_long_robots_answer_with_their_boxes_alone(make_sim):
    sim = fleet(make_sim, robot="longbot")
    eye = SimCamera(sim)
    looker = TruthLook(eye, headings=False)
    found = identify(eye, looker, links_of(sim), CFG)
    assert sorted(found.tracks) == ["robot1", "robot2", "robot3"]
    assert_each_track_is_its_robot(found, looker, eye)


def test_only_the_probed_robot_is_told_to_move(make_sim):
    sim = fleet(make_sim)
    eye = SimCamera(sim)
    links = links_of(sim)
    identify(eye, TruthLook(eye), links, CFG, names=["robot2"])
    assert any(not t.is_zero for t in links["robot2"].sent)
    assert all(t.is_zero for t in links["robot1"].sent + links["robot3"].sent)


@pytest.mark.slow
def test_a_robot_that_does_not_turn_is_left_unidentified_and_stopped(make_sim):
    sim = fleet(make_sim)
    eye = SimCamera(sim)
    looker = TruthLook(eye)
    links = links_of(sim, dead=("robot3",))  # its commands go nowhere
    found = identify(eye, looker, links, IdentifyConfig(attempts=1))
    assert found.unidentified == ["robot3"]
    assert sorted(found.tracks) == ["robot1", "robot2"]
    assert_each_track_is_its_robot(found, looker, eye)
    assert all(link.sent[-1] == STOP for link in links.values())


def test_a_stop_request_ends_it_with_every_robot_stopped(make_sim):
    sim = fleet(make_sim)
    eye = SimCamera(sim)
    stop, looker = StopRequest(), TruthLook(eye)

    def look_then_stop(frame):
        if frame.index == 6:  # mid-turn of the first robot
            stop.request()
        return looker(frame)

    links = links_of(sim)
    found = identify(eye, look_then_stop, links, CFG, stop=stop)
    assert found.tracks == {} and found.unidentified == ["robot1", "robot2", "robot3"]
    assert all(link.sent[-1] == STOP for link in links.values())
    assert sum(len(link.sent) for link in links.values()) < 3 * 10  # it did not go on


BOX = Box(100.0, 100.0, 140.0, 130.0)


def still(n, phi=0.0):
    return [Seen(BOX, phi) for _ in range(n)]


def test_a_still_robot_whose_heading_flips_now_and_then_answers_nothing():
    flipping = [Seen(BOX, math.pi if k % 5 == 0 else 0.0) for k in range(20)]  # 1 in 5
    assert response(still(6), flipping, CFG) < 1.0
    turning = [Seen(BOX, 0.6 * math.sin(math.pi * k / 19)) for k in range(20)]
    assert response(still(6), turning, CFG) > 1.0


def test_a_track_seen_moving_too_seldom_answers_nothing():
    turning = [Seen(BOX, 0.6) if k < 3 else None for k in range(20)]
    assert response(still(6), turning, CFG) == 0.0
    assert response([], still(20, 0.6), CFG) == 0.0  # never seen still: no reference


def test_the_answer_must_be_clearly_the_strongest():
    assert answer({1: 3.0, 2: 0.2}, CFG) == 1
    assert answer({1: 3.0, 2: 2.0}, CFG) is None  # two tracks moved: which one?
    assert answer({1: 0.8}, CFG) is None  # too little to be an answer
    assert answer({}, CFG) is None


def test_a_probe_is_one_short_turn_held_and_a_second_probe_turns_back():
    from camservo.fleet.identify import _probe_twist, probe_s

    turn_s = CFG.turn_rad / CFG.omega_radps
    assert probe_s(CFG) == pytest.approx(CFG.settle_s + turn_s + CFG.watch_s)
    assert probe_s(CFG) <= 1.5  # two probes of one robot stay under the 3 s
    assert _probe_twist(0.0, CFG) == STOP
    assert _probe_twist(CFG.settle_s + 0.1, CFG) == Twist(0.0, CFG.omega_radps)
    assert _probe_twist(CFG.settle_s + 0.1, CFG, -1.0) == Twist(0.0, -CFG.omega_radps)
    assert _probe_twist(CFG.settle_s + turn_s + 0.1, CFG) == STOP


def test_identification_picks_the_right_box_when_two_boxes_overlap(make_sim):
    others = [OtherRobotConfig(name="robot2", start_xy_m=(3.75, 3.7), start_yaw_deg=180.0)]
    sim = make_sim(
        room="office_1",
        actors=False,
        camera=CameraConfig(width_px=320, height_px=240, fps=FPS),
        start_xy_m=(3.5, 3.1),  # in front of robot2, seen from the camera
        start_yaw_deg=90.0,
        others=others,
    )
    eye = SimCamera(sim)
    eye.read()
    truths = eye.last_truths_for_evaluation
    assert truths["robot1"].box.iou(truths["robot2"].box) > 0.05  # they overlap
    looker = TruthLook(eye)
    found = identify(eye, looker, links_of(sim), CFG)
    assert sorted(found.tracks) == ["robot1", "robot2"] and not found.unidentified
    assert_each_track_is_its_robot(found, looker, eye)

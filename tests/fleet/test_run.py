"""Several robots along their own paths at once, on a perfect eye (the simulator's true
boxes and headings, test code), so that these tests check the loop: identification,
giving way, and every robot stopped on every way out."""

import math

import pytest

from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.fleet.config import FleetConfig
from camservo.fleet.identify import Seen
from camservo.fleet.run import FleetRobot, run_fleet
from camservo.fleet.tasks import FollowTask
from camservo.interrupt import StopRequest
from camservo.sim.config import CameraConfig, OtherRobotConfig
from camservo.sim.devices import SimCamera, SimRobot
from camservo.types import STOP, Twist
from fleetkit import TruthLook, truth_path

FPS = 10.0
# Two straight tracks across office_1's floor that cross in the middle.
TRACKS = {
    "robot1": [(1.6, 3.6), (5.4, 3.6)],
    "robot2": [(3.5, 1.8), (3.5, 5.6)],
}


def crossing(make_sim):
    sim = make_sim(
        room="office_1",
        actors=False,
        camera=CameraConfig(width_px=320, height_px=240, fps=FPS),
        others=[OtherRobotConfig(name="robot2", start_xy_m=(5.5, 6.5))],
    )
    eye = SimCamera(sim)
    paths = {name: truth_path(sim, eye, name, corners) for name, corners in TRACKS.items()}
    for name, corners in TRACKS.items():
        (x0, y0), (x1, y1) = corners
        sim.place_robot(x0, y0, math.atan2(y1 - y0, x1 - x0), name)
    return sim, eye, paths


def follower(path):
    return PathFollower(path, FollowerConfig(), path.robot_size_px)


def fleet_of(sim, paths, links=None):
    links = links or {name: SimRobot(sim, name) for name in paths}
    return [
        FleetRobot(name, links[name], FollowTask(follower(path), SafetyConfig()))
        for name, path in paths.items()
    ]


class Watch:
    """Per step: the closest distance between the robots (truth), and any command sent
    to a robot while its pose was another robot's box."""

    def __init__(self, sim, eye):
        self.sim, self.eye = sim, eye
        self.closest_m, self.wrong, self.reasons = math.inf, 0, []

    def __call__(self, step):
        bodies = [self.sim.body(n).state for n in self.sim.robot_names]
        (a, b) = bodies
        self.closest_m = min(self.closest_m, math.hypot(a.x_m - b.x_m, a.y_m - b.y_m))
        for name, pose in step.poses.items():
            if pose is None or step.commands[name].is_zero:
                continue
            if pose.box.iou(self.eye.last_truths_for_evaluation[name].box) < 0.5:
                self.wrong += 1
        self.reasons.append(step.reasons)


def at_end(sim, name, tol_m=0.2):
    s = sim.body(name).state
    x, y = TRACKS[name][-1]
    return math.hypot(s.x_m - x, s.y_m - y) < tol_m


@pytest.mark.slow
def test_two_robots_on_crossing_paths_both_arrive_one_giving_way(make_sim):
    sim, eye, paths = crossing(make_sim)
    watch = Watch(sim, eye)
    summary = run_fleet(
        eye, fleet_of(sim, paths), TruthLook(eye), FleetConfig(), SafetyConfig(), 120.0, watch
    )
    assert summary.completed, summary
    assert summary.identifications == 2
    assert at_end(sim, "robot1") and at_end(sim, "robot2")
    assert watch.wrong == 0
    assert watch.closest_m > 0.35  # the turtlebot2's size: they never touched
    gave_way = [r for r in watch.reasons if r["robot2"] == "giving way to robot1"]
    assert len(gave_way) > 10, "robot2 (the lower priority) never stood for robot1"
    # robot1 stands only while robot2 backs out of its way.
    for r in watch.reasons:
        if r["robot1"] == "giving way to robot2":
            assert r["robot2"] == "backing away from robot1"


class Dead(SimRobot):
    """A robot whose commands reach nothing: it never answers a probe."""

    def __init__(self, sim, name):
        super().__init__(sim, name)
        self.sent = []

    def send(self, twist, why="send"):
        self.sent.append(twist)
        return twist


@pytest.mark.slow
def test_a_robot_that_never_answers_gets_only_stop_and_the_run_gives_up(make_sim):
    sim, eye, paths = crossing(make_sim)
    dead = Dead(sim, "robot2")
    links = {"robot1": SimRobot(sim, "robot1"), "robot2": dead}
    safety = SafetyConfig(give_up_s=3.0)
    summary = run_fleet(
        eye, fleet_of(sim, paths, links), TruthLook(eye), FleetConfig(), safety, 60.0
    )
    assert not summary.completed
    assert summary.fault == "robot2: not identified: no track answered 3 rounds"
    # Only its probes' turns were asked of it; nothing of its path.
    assert all(t.v_mps == 0.0 for t in dead.sent) and dead.sent[-1] == STOP


def test_a_stop_request_stops_every_robot(make_sim):
    sim, eye, paths = crossing(make_sim)
    stop = StopRequest()

    def stop_once_driving(step):
        if any(not c.is_zero for c in step.commands.values()):
            stop.request()

    robots = fleet_of(sim, paths)
    summary = run_fleet(
        eye, robots, TruthLook(eye), FleetConfig(), SafetyConfig(), 60.0, stop_once_driving, stop
    )
    assert summary.interrupted and not summary.completed
    for robot in robots:
        assert robot.link.last_sent == STOP


class UnsureOf(TruthLook):
    """The perfect eye, unsure of one robot's heading: sure enough for a probe (0.2), not
    for the controller (safety.min_heading_confidence, 0.5)."""

    def __init__(self, eye, name):
        super().__init__(eye)
        self.name = name

    def __call__(self, frame):
        seen = super().__call__(frame)
        for track_id, s in seen.items():
            if self.truth_of_track[track_id][0] == self.name:
                seen[track_id] = Seen(s.box, s.phi_rad, s.score, confidence=0.3)
        return seen


@pytest.mark.slow
def test_a_robot_unsure_of_its_heading_turns_slowly_on_the_spot_as_one_robot_does(make_sim):
    sim, eye, paths = crossing(make_sim)
    safety = SafetyConfig()
    commands = []
    summary = run_fleet(
        eye, fleet_of(sim, paths), UnsureOf(eye, "robot2"), FleetConfig(), safety, 12.0,
        lambda step: commands.append((step.commands, step.reasons)),
    )  # fmt: skip
    assert summary.identifications == 2  # a probe watches headings from 0.2 on
    unsure = [c["robot2"] for c, r in commands if (r["robot2"] or "").startswith("low heading")]
    assert Twist(0.0, safety.unsure_turn_omega_radps) in unsure
    assert all(t.v_mps == 0.0 for t in unsure)
    assert any(c["robot1"].v_mps > 0 for c, _ in commands)  # the other drives on


class Finished:
    """A task at its end whose robot stood for a fault a while ago."""

    moves_away = False
    done = True
    latched = None

    def limits(self):
        return 0.3, 1.0

    def check(self, now_s, frame_t_s, pose, v_mps, linked):
        return None


def test_a_robot_at_its_end_never_gives_up_for_a_stop_before_it():
    from camservo.control.safety import CommandLimiter
    from camservo.fleet.run import _command, _Member, _Step
    from camservo.fleet.separation import Give

    link = type("Reachable", (), {"reachable": True})()
    m = _Member(FleetRobot("robot1", link, Finished()), CommandLimiter(SafetyConfig(), 0.3, 1.0))
    m.track_id, m.faulted_since_s = 1, 0.0  # stopped for something 100 s ago
    twist, reason = _command(m, {}, {}, Give(), _Step(100.0, 100.0, False), FleetConfig())
    assert twist == STOP and reason is None
    assert m.faulted_since_s is None


@pytest.mark.slow
def test_a_robot_that_is_not_driven_is_kept_clear_of(make_sim):
    """robot2 has no task and stands on robot1's path: robot1 stops short of it."""
    sim, eye, paths = crossing(make_sim)
    sim.place_robot(4.2, 3.6, math.pi / 2, "robot2")
    watch = Watch(sim, eye)
    only = {"robot1": paths["robot1"]}
    summary = run_fleet(
        eye, fleet_of(sim, only), TruthLook(eye), FleetConfig(), SafetyConfig(), 20.0, watch
    )
    assert summary.fault == "not every robot finished its task in 20 s"
    assert watch.closest_m > 0.5  # it never came near
    assert any((r["robot1"] or "").startswith("giving way to track") for r in watch.reasons)
    s = sim.body("robot1").state
    assert s.x_m > 1.9  # it drove up to it first

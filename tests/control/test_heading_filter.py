"""The heading filter: the robot's own track calibrates a biased network; commands bridge
doubt; a flipped reading is dropped."""

import dataclasses
import math

import pytest

from camservo.angles import wrap_pi
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.heading_filter import HeadingFilter, HeadingFilterConfig
from camservo.control.path import ImagePath
from camservo.control.run import run_follow
from camservo.types import Box, RobotPose, Twist
from control.fakes import TopDownWorld, WorldCamera, WorldPerception, WorldRobot

PATH = ImagePath(image_wh=(600, 400), corners_px=[(50, 200), (550, 200)])


class Network(WorldPerception):
    """The truth, plus a bias, a flip window or a doubt window."""

    def __init__(self, world, bias_deg=0.0, flip=(None, None), unsure=(None, None)):
        super().__init__(world, unsure=unsure)
        self.bias_rad, self.flip = math.radians(bias_deg), flip

    def observe(self, frame):
        pose = super().observe(frame)
        phi = pose.phi_rad + self.bias_rad
        if self.flip[0] is not None and self.flip[0] <= self.world.t < self.flip[1]:
            phi += math.pi
        return dataclasses.replace(pose, phi_rad=phi)


WITH_FILTER = FollowerConfig(heading_filter={"enabled": True})


def run(network_factory, cfg=WITH_FILTER):
    world = TopDownWorld(u=50.0, v=200.0)
    steps = []
    summary = run_follow(
        WorldCamera(world, image_wh=PATH.image_wh),
        WorldRobot(world),
        network_factory(world),
        PathFollower(PATH, cfg, reference_size_px=30.0),
        SafetyConfig(),
        on_step=lambda s: steps.append((s, world.phi)),
    )
    return summary, steps


def heading_errors_deg(steps, t_from_s):
    return [
        abs(math.degrees(wrap_pi(s.pose.phi_rad - true_phi)))
        for s, true_phi in steps
        if s.pose is not None and s.t_s >= t_from_s and s.mode == "follow"
    ]


def test_the_track_removes_a_networks_bias_while_driving():
    _, steps = run(lambda w: Network(w, bias_deg=-8.0))
    late = heading_errors_deg(steps, 8.0)
    assert late and max(late) < 2.0  # the network alone is 8 degrees off throughout


def test_a_doubt_while_driving_straight_is_bridged_not_stopped():
    summary, steps = run(lambda w: Network(w, unsure=(4.0, 7.0)))
    during = [s.command for s, _ in steps if 4.5 <= s.t_s < 7.0]
    assert summary.completed and during and all(c.v_mps > 0 for c in during)
    assert max(heading_errors_deg(steps, 4.0)) < 3.0


def test_a_flipped_network_reading_is_dropped():
    summary, steps = run(lambda w: Network(w, flip=(4.0, 4.5)))
    assert summary.completed
    assert max(heading_errors_deg(steps, 3.0)) < 3.0


def test_without_the_filter_a_doubt_still_stops_the_robot():
    no_filter = FollowerConfig(heading_filter={"enabled": False})
    _, steps = run(lambda w: Network(w, unsure=(4.0, 7.0)), cfg=no_filter)
    assert all(s.command.v_mps == 0 for s, _ in steps if 4.5 <= s.t_s < 7.0)


def pose(phi_deg, t_s, u_px=100.0, confidence=0.9):
    box = Box(u_px - 15, 185, u_px + 15, 215)
    return RobotPose(u_px, 200.0, math.radians(phi_deg), box, t_s, 0.9, confidence)


def test_a_commanded_turn_predicts_the_heading_and_widens_the_doubt():
    f = HeadingFilter(HeadingFilterConfig(enabled=True))
    f.observe(pose(0.0, 0.0), 0.0)
    sigma0 = f.sigma_deg
    f.commanded(Twist(0.0, 0.5))
    out = f.observe(pose(90.0, 1.0, confidence=0.1), 1.0)  # an unsure reading: unused
    assert math.degrees(out.phi_rad) == pytest.approx(math.degrees(0.5), abs=1e-6)
    assert f.sigma_deg > sigma0


def test_doubt_grows_until_the_filter_itself_is_unsure():
    f = HeadingFilter(HeadingFilterConfig(enabled=True))
    f.observe(pose(0.0, 0.0), 0.0)
    f.commanded(Twist(0.0, 0.8))
    confidences = [
        f.observe(pose(0.0, t, confidence=0.1), t).heading_confidence for t in range(1, 9)
    ]
    assert confidences[0] > 0.5 and confidences[-1] < 0.5  # turning blind cannot last

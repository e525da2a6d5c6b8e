"""The follower's decisions on image poses: which way it turns, when it switches, the end."""

import math

import pytest

from camservo.control.config import FollowerConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.types import Box, RobotPose

PATH = ImagePath(image_wh=(400, 400), corners_px=[(50, 200), (350, 200), (350, 50)])


def pose(u, v, phi, t=0.0, size=30.0):
    h = size / 2
    return RobotPose(u, v, phi, Box(u - h, v - h, u + h, v + h), t)


def following(**cfg):
    f = PathFollower(PATH, FollowerConfig(**cfg), reference_size_px=30.0)
    f.mode = "follow"
    return f


def test_starts_by_turning_on_the_spot_towards_the_first_segment():
    f = PathFollower(PATH, FollowerConfig(), reference_size_px=30.0)
    cmd = f.step(pose(50, 200, math.pi / 2))  # facing up, the segment goes right
    assert f.mode == "align" and cmd.v_mps == 0 and cmd.omega_radps < 0  # clockwise
    cmd = f.step(pose(50, 200, 0.01))
    assert f.mode == "follow" and cmd.v_mps > 0


def test_left_of_the_path_steers_clockwise_right_of_it_counter_clockwise():
    assert following().step(pose(100, 180, 0.0)).omega_radps < 0  # above = left of travel
    assert following().step(pose(100, 220, 0.0)).omega_radps > 0


def test_heading_error_is_wrapped_at_zero():
    # phi just below 2 pi is a small clockwise error: turn counter-clockwise, a little.
    cmd = following().step(pose(100, 200, 2 * math.pi - 0.05))
    assert 0 < cmd.omega_radps < 0.2
    cmd = following().step(pose(100, 200, 0.05))
    assert -0.2 < cmd.omega_radps < 0


def test_speed_falls_with_heading_error():
    straight = following().step(pose(100, 200, 0.0)).v_mps
    skewed = following().step(pose(100, 200, math.radians(30))).v_mps
    assert straight == pytest.approx(0.2) and 0 < skewed < straight
    assert following().step(pose(100, 200, math.radians(60))).v_mps == 0


def test_reaching_a_corner_switches_to_the_turn_then_the_next_segment():
    f = following()
    f.step(pose(345, 200, 0.0))
    assert f.mode == "follow" and f.k == 0  # 5 px short of the corner
    cmd = f.step(pose(350.5, 200, 0.0))
    assert f.mode == "align" and f.k == 1 and cmd.v_mps == 0 and cmd.omega_radps > 0
    f.step(pose(350, 200, math.pi / 2))
    assert f.mode == "follow" and f.k == 1


def test_the_last_corner_ends_stopped():
    f = following()
    f.k = 1
    assert not f.step(pose(350, 55, math.pi / 2)).is_zero
    assert f.step(pose(350, 49.5, math.pi / 2)).is_zero and f.done
    assert f.step(pose(300, 300, 0.0)).is_zero  # and stays stopped


def test_compensation_scales_the_correction_with_the_apparent_size():
    near, far = pose(100, 190, 0.0, size=60.0), pose(100, 190, 0.0, size=15.0)
    plain = [following(compensate_projection=False).step(p).omega_radps for p in (near, far)]
    comp = [following(compensate_projection=True).step(p).omega_radps for p in (near, far)]
    assert plain[0] == pytest.approx(plain[1])  # 10 px is 10 px anywhere
    assert abs(comp[1]) > abs(comp[0])  # 10 px far away is more metres: a larger correction

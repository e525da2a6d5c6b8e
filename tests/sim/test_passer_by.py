"""The scripted passer-by: where the person walks, and that it hides the robot a while."""

import math

import pytest

from camservo.sim.config import PasserByConfig, SimConfig
from camservo.sim.passer_by import crossing_pose, plan_crossing


@pytest.mark.parametrize(("robot", "camera"), [((2.0, 3.0), (2.0, -1.0)), ((5.0, 1.0), (0.5, 4.0))])
def test_the_person_stands_in_the_line_of_sight_and_crosses_it_square(robot, camera):
    cfg = PasserByConfig(at_s=3.0, gap_m=0.5, stand_s=2.0, walk_m=1.0, speed_mps=0.5)
    c = plan_crossing(cfg, robot, camera, t0_s=10.0)
    to_camera = math.atan2(camera[1] - robot[1], camera[0] - robot[0])
    assert math.dist(c.stand_xy_m, robot) == pytest.approx(0.5)
    assert math.atan2(c.stand_xy_m[1] - robot[1], c.stand_xy_m[0] - robot[0]) == pytest.approx(
        to_camera
    )
    walk = (c.end_xy_m[0] - c.start_xy_m[0], c.end_xy_m[1] - c.start_xy_m[1])
    assert math.dist(c.start_xy_m, c.stand_xy_m) == pytest.approx(1.0)
    assert walk[0] * math.cos(to_camera) + walk[1] * math.sin(to_camera) == pytest.approx(0.0)
    # Out of the room before and after; 2 s walking in, 2 s standing facing the camera.
    assert crossing_pose(c, 9.9) is None and crossing_pose(c, 10.0 + 6.1) is None
    assert crossing_pose(c, 11.0)[:2] == pytest.approx(
        ((c.start_xy_m[0] + c.stand_xy_m[0]) / 2, (c.start_xy_m[1] + c.stand_xy_m[1]) / 2)
    )
    x, y, yaw = crossing_pose(c, 13.0)
    assert (x, y) == pytest.approx(c.stand_xy_m) and yaw == pytest.approx(to_camera)
    assert crossing_pose(c, 16.0)[:2] == pytest.approx(c.end_xy_m)


def test_a_camera_over_the_robot_still_gives_a_crossing():
    c = plan_crossing(PasserByConfig(at_s=0.0), (1.0, 1.0), (1.0, 1.0), t0_s=0.0)
    assert all(math.isfinite(v) for p in (c.start_xy_m, c.end_xy_m) for v in p)


@pytest.mark.parametrize(("room", "robot"), [("office_1", "turtlebot2"), ("workshop", "minibot")])
def test_the_passer_by_hides_the_robot_for_about_the_time_it_stands(make_sim, room, robot):
    fps = 10
    sim = make_sim(room=room, robot=robot, actors=False, passer_by={"at_s": 0.5, "stand_s": 2.0})
    visible = [sim.capture()[1].truth.visible_fraction for _ in range(60)]
    hidden_s = sum(v < 0.5 for v in visible) / fps
    assert min(visible[:5]) > 0.9 and min(visible[-5:]) > 0.9  # before, and after
    assert 1.8 <= hidden_s <= 3.5, hidden_s


def test_a_passer_by_with_wrong_numbers_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"passer_by\.gap_m"):
        SimConfig.model_validate({"passer_by": {"at_s": 1.0, "gap_m": -1}})
    with pytest.raises(ValueError, match=r"passer_by\.at_s"):
        SimConfig.model_validate({"passer_by": {"at_s": math.nan}})

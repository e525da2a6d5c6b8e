"""The built-in robots of other shapes: a long one turning about its rear axle, a small one."""

import math

import cv2
import numpy as np
import pytest

from camservo.sim.config import CameraConfig, MotionConfig
from camservo.sim.robots import BUILTIN_ROBOTS, get_robot

CAMERA = CameraConfig(width_px=320, height_px=240, fps=10)


def _box_at(sim, yaw_deg):
    sim.place_robot(sim.state.x_m, sim.state.y_m, math.radians(yaw_deg))
    return sim.render(0)


def _centre_shift(sim):
    """How far the box's centre moves between facing +x and facing -x, in box widths."""
    a, b = _box_at(sim, 0).truth.box, _box_at(sim, 180).truth.box
    return math.hypot(*np.subtract(a.centre_px, b.centre_px)) / max(a.width_px, b.width_px)


def test_longbot_turns_about_its_rear_axle(make_sim):
    long = make_sim(room="office_1", robot="longbot", actors=False, camera=CAMERA)
    round_ = make_sim(room="office_1", robot="turtlebot2", actors=False, camera=CAMERA)
    # Its body swings around the axle, 0.17 m behind its middle: facing the other way,
    # its box lies a third of a body length or more to the other side.
    assert _centre_shift(long) > 0.4
    assert _centre_shift(round_) < 0.1
    # The state is the turning point, which lies in the body at every heading.
    for yaw_deg in range(0, 360, 45):
        box = _box_at(long, yaw_deg).truth.box
        uv, _ = long.camera.project(np.array([[long.state.x_m, long.state.y_m, 0.0]]))
        assert box.u1 <= uv[0, 0] <= box.u2 and box.v1 <= uv[0, 1] <= box.v2


def test_the_turning_point_is_a_setting(make_sim):
    assert get_robot("longbot").pivot_x_m == pytest.approx(-0.17)
    centred = make_sim(
        room="office_1",
        robot="longbot",
        actors=False,
        camera=CAMERA,
        motion=MotionConfig(pivot_x_m=0.0),
    )
    assert _centre_shift(centred) < 0.15


def test_minibot_is_about_half_the_turtlebot2(make_sim):
    widths = {}
    for robot in ("minibot", "turtlebot2"):
        sim = make_sim(room="office_1", robot=robot, actors=False, camera=CAMERA)
        widths[robot] = _box_at(sim, 90).truth.box.width_px
    assert 0.35 < widths["minibot"] / widths["turtlebot2"] < 0.65


def _toward_vs_away(make_sim, robot):
    """Mean difference between the robot's crops facing away from the camera and toward it."""
    sim = make_sim(room="office_1", robot=robot, actors=False, camera=CAMERA)
    crops = []
    for yaw_deg in (90, 270):  # the camera looks along +y in office_1
        render = _box_at(sim, yaw_deg)
        u1, v1, u2, v2 = (round(x) for x in render.truth.box.xyxy_px)
        crops.append(cv2.resize(render.image_bgr[v1:v2, u1:u2], (32, 32)).astype(float))
    return float(np.abs(crops[0] - crops[1]).mean())


@pytest.mark.parametrize("robot", ["longbot", "minibot"])
def test_front_and_back_look_different(make_sim, robot):
    """Their front and back differ more than the turtlebot2's (dark on purpose, whose
    only cue is a sensor bar): the heading network can tell them apart."""
    assert _toward_vs_away(make_sim, robot) > 2 * _toward_vs_away(make_sim, "turtlebot2")


def test_every_built_in_robot_has_a_description_and_a_urdf():
    for name, spec in BUILTIN_ROBOTS.items():
        assert spec.name == name and spec.urdf_path.is_file() and spec.description

import math

import numpy as np
import pytest

from camservo.types import Box, Frame, RobotPose, Twist


def test_frame_accepts_bgr_uint8():
    f = Frame(np.zeros((4, 6, 3), np.uint8), 1.5, 3)
    assert f.size_wh == (6, 4)


@pytest.mark.parametrize(
    ("image", "t_s", "index", "match"),
    [
        (np.zeros((4, 6), np.uint8), 0.0, 0, "shape"),
        (np.zeros((4, 6, 3), np.float32), 0.0, 0, "uint8"),
        (np.zeros((4, 6, 3), np.uint8), math.nan, 0, "finite"),
        (np.zeros((4, 6, 3), np.uint8), 0.0, -1, "index"),
    ],
)
def test_frame_rejects_bad_input(image, t_s, index, match):
    with pytest.raises(ValueError, match=match):
        Frame(image, t_s, index)


def test_box_geometry():
    b = Box(10, 20, 30, 60)
    assert b.centre_px == (20, 40)
    assert b.bottom_centre_px == (20, 60)
    assert (b.width_px, b.height_px, b.area_px2) == (20, 40, 800)
    assert Box.from_xyxy(np.array([10, 20, 30, 60])) == b


@pytest.mark.parametrize(
    ("other", "iou"),
    [(Box(10, 20, 30, 60), 1.0), (Box(30, 20, 50, 60), 0.0), (Box(20, 20, 40, 60), 1 / 3)],
)
def test_box_iou(other, iou):
    assert Box(10, 20, 30, 60).iou(other) == pytest.approx(iou)


@pytest.mark.parametrize(
    "xyxy", [(0, 0, 0, 1), (5, 0, 1, 1), (0, 0, math.nan, 1), (0, 0, 1, math.inf)]
)
def test_box_rejects_degenerate_and_nan(xyxy):
    with pytest.raises(ValueError, match="Box"):
        Box(*xyxy)


def test_box_clipped():
    assert Box(-5, -5, 10, 10).clipped((8, 6)) == Box(0, 0, 8, 6)
    assert Box(20, 20, 30, 30).clipped((8, 6)) is None


def test_robot_pose_wraps_heading():
    pose = RobotPose(1, 2, -math.pi / 2, Box(0, 0, 2, 4), t_s=0.0)
    assert pose.phi_rad == pytest.approx(1.5 * math.pi)


def test_robot_pose_rejects_nan():
    with pytest.raises(ValueError, match="phi_rad"):
        RobotPose(1, 2, math.nan, Box(0, 0, 2, 4), t_s=0.0)


def test_twist_clipping_and_zero():
    assert Twist(2.0, -5.0).clipped(0.5, 1.0) == Twist(0.5, -1.0)
    assert Twist().is_zero
    with pytest.raises(ValueError, match="v_mps"):
        Twist(math.nan, 0.0)

"""The geometry of an image path, in image coordinates where v points down."""

import math

import pytest
from pydantic import ValidationError

from camservo.control.path import ImagePath, Segment, distance_to_path_px


def test_cross_track_sign_on_both_sides_of_a_rightward_segment():
    seg = Segment((0.0, 100.0), (100.0, 100.0))
    assert seg.cross_track_px(50, 90) == pytest.approx(10.0)  # above on screen: left of travel
    assert seg.cross_track_px(50, 110) == pytest.approx(-10.0)  # below: right of travel


def test_cross_track_sign_on_an_upward_segment():
    seg = Segment((100.0, 200.0), (100.0, 0.0))  # up the screen: phi = pi / 2
    assert seg.heading_rad == pytest.approx(math.pi / 2)
    assert seg.cross_track_px(90, 100) == pytest.approx(10.0)  # left of upward travel
    assert seg.cross_track_px(110, 100) == pytest.approx(-10.0)


def test_along_and_length():
    seg = Segment((0.0, 0.0), (30.0, 40.0))
    assert seg.length_px == pytest.approx(50.0)
    assert seg.along_px(30, 40) == pytest.approx(50.0)
    assert seg.along_px(-3, -4) == pytest.approx(-5.0)


def test_distance_to_the_polyline_uses_the_nearest_segment():
    path = ImagePath(image_wh=(200, 200), corners_px=[(0, 100), (100, 100), (100, 0)])
    assert distance_to_path_px(path, 50, 120) == pytest.approx(20.0)
    assert distance_to_path_px(path, 130, 50) == pytest.approx(30.0)
    assert distance_to_path_px(path, 110, 110) == pytest.approx(math.hypot(10, 10))


@pytest.mark.parametrize(
    ("corners", "message"),
    [
        ([(1, 1)], "at least 2"),
        ([(1, 1), (float("nan"), 2)], "finite"),
        ([(1, 1), (500, 2)], "outside"),
        ([(1, 1), (1, 1.5)], "starts where it ends"),
    ],
)
def test_bad_paths_are_refused_with_a_reason(corners, message):
    with pytest.raises(ValidationError, match=message):
        ImagePath(image_wh=(200, 200), corners_px=corners)


def test_leaving_points_start_the_segments_after_each_inner_corner():
    path = ImagePath(
        image_wh=(200, 200),
        corners_px=[(0, 100), (100, 100), (100, 0)],
        leaving_px=[(104, 97)],  # where the robot's point is once it faces up the screen
    )
    first, second = path.segments
    assert (first.a_px, first.b_px) == ((0, 100), (100, 100))
    assert (second.a_px, second.b_px) == ((104, 97), (100, 0))
    assert distance_to_path_px(path, 104, 50) == pytest.approx(abs(second.cross_track_px(104, 50)))


@pytest.mark.parametrize(
    ("leaving", "message"),
    [([], "1 inner corners"), ([(1, 1), (2, 2)], "1 inner corners"), ([(300, 1)], "outside")],
)
def test_bad_leaving_points_are_refused(leaving, message):
    with pytest.raises(ValidationError, match=message):
        ImagePath(
            image_wh=(200, 200), corners_px=[(0, 100), (100, 100), (100, 0)], leaving_px=leaving
        )

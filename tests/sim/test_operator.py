"""The simulated operator draws the robot where a person would see it."""

import math

from camservo.sim.operator import _drawable_box, _nearest_whole
from camservo.truth import GroundTruth
from camservo.types import Box

SEEN = Box(10, 10, 30, 20)


def _truth(k, box, visible, yaw_rad=0.0, x_m=1.0):
    return GroundTruth(k, k * 0.1, x_m, 2.0, yaw_rad, 0.0, box, visible)


def test_a_hidden_robot_is_drawn_as_it_stands_in_the_nearest_frame_of_the_same_pose():
    truths = [
        _truth(0, Box(0, 0, 9, 9), 1.0, yaw_rad=1.0),  # the robot turned: another pose
        _truth(1, None, 0.0),  # the frame asked for: a passer-by hides the robot
        _truth(2, Box(10, 10, 20, 20), 0.5),  # half hidden
        _truth(3, SEEN, 1.0, yaw_rad=math.radians(2.0)),  # near enough the same pose
        _truth(4, Box(0, 0, 5, 5), 1.0),  # the same pose, further away in time
    ]
    assert _drawable_box(truths, 1) == SEEN
    assert _drawable_box(truths, 2) == SEEN


def test_the_frame_s_own_box_when_the_robot_shows_there():
    truths = [_truth(0, SEEN, 0.95), _truth(1, Box(0, 0, 5, 5), 1.0)]
    assert _drawable_box(truths, 0) == SEEN


def test_no_box_from_a_frame_where_the_robot_stood_elsewhere():
    truths = [_truth(0, Box(10, 10, 20, 20), 0.4), _truth(1, SEEN, 1.0, x_m=1.5)]
    assert _drawable_box(truths, 0) == Box(10, 10, 20, 20)


def _spin(first, last, more=()):
    from camservo.spin.schema import DrawnBox, SpinAnnotation

    drawn = [DrawnBox(frame=f, box_xyxy_px=(1, 1, 9, 9)) for f in more]
    box = (1.0, 1.0, 9.0, 9.0)
    return SpinAnnotation(
        first_frame=first, last_frame=last, first_box_xyxy_px=box, last_box_xyxy_px=box,
        more_boxes=drawn,
    )  # fmt: skip


def test_a_box_asked_for_where_the_robot_is_hidden_is_drawn_a_few_frames_on():
    # Frames 10 to 13 hidden, 14 drawn already: 9 is the nearest frame to draw on.
    visible = {10: 0.0, 11: 0.2, 12: 0.0, 13: 0.5, 14: 1.0}
    truths = [_truth(k, SEEN, visible.get(k, 1.0)) for k in range(40)]
    assert _nearest_whole(truths, _spin(0, 39, more=[14]), 12) == 9
    assert _nearest_whole(truths, _spin(0, 39), 12) == 14
    # Hidden throughout the eighth of the spin around it: none.
    assert _nearest_whole([_truth(k, None, 0.0) for k in range(40)], _spin(0, 39), 12) is None

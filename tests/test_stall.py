"""The still-box and frozen-picture watches shared by the wander and the follow loop."""

import numpy as np

from camservo.stall import FrozenPictureWatch, StillBoxWatch


def feed(watch, points, width_px=20.0):
    return [watch.stands_still(d, u, v, width_px) for d, u, v in points]


def test_a_still_box_stands_still_once_a_full_window_is_covered():
    # Travel in uneven steps that never land on the window's start exactly.
    watch = StillBoxWatch(window=0.4, still_box_widths=0.05)
    out = feed(watch, [(0.13 * k, 100.0, 50.0) for k in range(5)])
    assert out == [False, False, False, False, True]  # only 0.52 covers the 0.4 window


def test_a_box_that_moved_within_the_window_does_not():
    watch = StillBoxWatch(window=0.4, still_box_widths=0.05)
    out = feed(watch, [(0.1 * k, 100.0 + 0.5 * k, 50.0) for k in range(8)])  # 2 px in 0.4
    assert not any(out)


def test_no_travel_keeps_one_point_and_reset_forgets():
    watch = StillBoxWatch(window=0.4, still_box_widths=0.05)
    feed(watch, [(0.0, 100.0 + k, 50.0) for k in range(1000)])  # turning on the spot
    assert len(watch.points) == 1
    feed(watch, [(0.5, 1099.0, 50.0)])
    watch.reset()
    assert not watch.stands_still(0.6, 1099.0, 50.0, 20.0)


def test_zero_widths_never_stands_still():
    watch = StillBoxWatch(window=0.4, still_box_widths=0.0)
    assert not any(feed(watch, [(0.1 * k, 100.0, 50.0) for k in range(20)]))


def picture(value):
    return np.full((8, 8, 3), value, np.uint8)


def test_a_picture_unchanged_through_commanded_motion_is_frozen_until_it_changes():
    watch = FrozenPictureWatch(timeout_s=0.5)
    seen = [watch.update(t / 10, picture(7), moving=True) for t in range(10)]
    assert seen[:6] == [False] * 6 and all(seen[6:])  # over 0.5 s of motion, unchanged
    assert watch.update(1.0, picture(7), moving=False)  # stopped, still stuck: still frozen
    assert not watch.update(1.1, picture(8), moving=False)  # a new picture clears it
    assert not watch.update(1.2, picture(8), moving=True)


def test_a_still_picture_is_no_fault_while_the_robot_stands_still_or_the_picture_changes():
    watch = FrozenPictureWatch(timeout_s=0.5)
    assert not any(watch.update(t / 10, picture(7), moving=False) for t in range(30))
    # Told to move at last: the timeout counts from then, not from the last change.
    assert not any(watch.update(3.0 + t / 10, picture(7), moving=True) for t in range(5))
    assert not any(watch.update(4.0 + t / 10, picture(t), moving=True) for t in range(30))

"""The still-box watch shared by the wander and the follow loop."""

from camservo.stall import StillBoxWatch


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

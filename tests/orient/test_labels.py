import math

import numpy as np
import pytest

from camservo.orient.labels import box_track_labels


def track(n=50, dt=0.1, velocity_px_s=(30.0, -40.0)):
    t = np.arange(n) * dt
    centres = np.stack([100 + velocity_px_s[0] * t, 200 + velocity_px_s[1] * t], axis=1)
    return t, centres


def test_straight_track_labels_its_image_heading():
    t, c = track()
    phi = box_track_labels(t, c, np.zeros(len(t), bool), interval_s=0.5, min_move_px=5)
    # Moving right and up the screen: atan2(40, 30).
    expected = math.atan2(40, 30)
    labelled = phi[np.isfinite(phi)]
    assert len(labelled) == len(t) - 5  # the last 0.5 s has no later frame
    np.testing.assert_allclose(labelled, expected)


@pytest.mark.parametrize(
    ("vel", "expected"), [((-10, 0), math.pi), ((0, 10), 1.5 * math.pi), ((10, 1e-9), 0.0)]
)
def test_headings_follow_the_image_convention(vel, expected):
    t, c = track(velocity_px_s=vel)
    phi = box_track_labels(t, c, np.zeros(len(t), bool), 1.0, 1.0)
    assert phi[0] == pytest.approx(expected, abs=1e-6) or phi[0] == pytest.approx(
        expected + 2 * math.pi
    )


def test_small_moves_missing_detections_and_turns_get_no_label():
    t, c = track(velocity_px_s=(10.0, 0.0))  # 5 px per 0.5 s
    assert np.isnan(box_track_labels(t, c, np.zeros(len(t), bool), 0.5, 6.0)).all()
    c[10] = np.nan
    turning = np.zeros(len(t), bool)
    turning[30] = True
    phi = box_track_labels(t, c, turning, 0.5, 1.0)
    assert np.isnan(phi[10]) and np.isnan(phi[5])  # no detection at 10: neither 10 nor 5
    assert np.isnan(phi[25:31]).all()  # a turn at 30 spoils 25..30
    assert np.isfinite(phi[24]) and np.isfinite(phi[31])


def test_bad_shapes_and_empty_input():
    with pytest.raises(ValueError, match="centres_px"):
        box_track_labels(np.arange(3.0), np.zeros((2, 2)), np.zeros(3, bool), 0.5, 1.0)
    assert box_track_labels(np.zeros(0), np.zeros((0, 2)), np.zeros(0, bool), 0.5, 1.0).size == 0


def test_a_box_that_changes_size_gets_no_label():
    t, c = track()  # 0.1 s frames, labels 0.5 s ahead
    sizes = np.full((len(t), 2), 40.0)
    sizes[20] = (40.0, 52.0)  # something crosses in front for one frame: 30 % taller
    still = np.zeros(len(t), bool)
    phi = box_track_labels(t, c, still, 0.5, 5, sizes, max_size_ratio=1.2)
    assert np.isnan(phi[15:21]).all()  # every interval that spans frame 20
    assert np.isfinite(phi[14]) and np.isfinite(phi[21])
    loose = box_track_labels(t, c, still, 0.5, 5, sizes, max_size_ratio=1.5)
    np.testing.assert_array_equal(loose, box_track_labels(t, c, still, 0.5, 5))
    sizes[25] = np.nan  # a frame without a detection does not count as a size change
    assert np.isfinite(box_track_labels(t, c, still, 0.5, 5, sizes, 1.2)[24])


def test_the_size_check_needs_the_sizes():
    t, c = track(n=5)
    with pytest.raises(ValueError, match="sizes_px"):
        box_track_labels(t, c, np.zeros(5, bool), 0.5, 1.0, None, max_size_ratio=1.2)

import math

import numpy as np
import pytest

from camservo.orient.config import OrientLabelConfig
from camservo.orient.labels import BANDS, box_track_labels, label_coverage, sector_weights


def track(n=50, dt=0.1, velocity_px_s=(30.0, -40.0), size_px=40.0):
    """Times and boxes of a robot driving straight at a constant image velocity."""
    t = np.arange(n) * dt
    centres = np.stack([100 + velocity_px_s[0] * t, 200 + velocity_px_s[1] * t], axis=1)
    half = np.broadcast_to(np.asarray(size_px, float).reshape(-1, 1) / 2, (n, 2))
    return t, np.concatenate([centres - half, centres + half], axis=1)


def labels(t, boxes, turning=None, **cfg):
    turning = np.zeros(len(t), bool) if turning is None else turning
    return box_track_labels(t, boxes, turning, OrientLabelConfig(**cfg))


def test_straight_track_labels_its_image_heading():
    t, b = track()
    phi = labels(t, b, interval_s=0.5, max_interval_s=0.5, min_move_px=5)
    # Moving right and up the screen: atan2(40, 30).
    expected = math.atan2(40, 30)
    labelled = phi[np.isfinite(phi)]
    assert len(labelled) == len(t) - 5  # the last 0.5 s has no later frame
    np.testing.assert_allclose(labelled, expected)


@pytest.mark.parametrize(
    ("vel", "expected"), [((-10, 0), math.pi), ((0, 10), 1.5 * math.pi), ((10, 1e-9), 0.0)]
)
def test_headings_follow_the_image_convention(vel, expected):
    t, b = track(velocity_px_s=vel)
    phi = labels(t, b, min_move_px=1.0)
    assert phi[0] == pytest.approx(expected, abs=1e-6) or phi[0] == pytest.approx(
        expected + 2 * math.pi
    )


def test_the_motion_needed_is_in_box_sizes():
    # 10 px a second: a tenth of a 100 px box, half of a 20 px one.
    t, near = track(velocity_px_s=(10.0, 0.0), size_px=100.0)
    _, far = track(velocity_px_s=(10.0, 0.0), size_px=20.0)
    cfg = {"interval_s": 1.0, "max_interval_s": 1.0, "min_move_box": 0.2, "min_move_px": 2.0}
    assert np.isnan(labels(t, near, **cfg)).all()
    assert np.isfinite(labels(t, far, **cfg)[: len(t) - 10]).all()


def test_a_slow_box_waits_for_a_later_partner_up_to_max_interval():
    t, b = track(n=60, velocity_px_s=(0.0, -6.0), size_px=40.0)  # 6 px/s; needs 8 px
    cfg = {"interval_s": 1.0, "min_move_box": 0.2, "min_move_px": 2.0}
    assert np.isnan(labels(t, b, max_interval_s=1.0, **cfg)).all()
    phi = labels(t, b, max_interval_s=2.0, **cfg)
    # 8 px take 1.33 s: every frame with 1.4 s of track after it has a label, upward.
    assert np.isfinite(phi[: len(t) - 14]).all() and np.isnan(phi[len(t) - 13 :]).all()
    np.testing.assert_allclose(phi[np.isfinite(phi)], math.pi / 2)


def test_a_turn_ends_the_wait_for_a_partner():
    t, b = track(n=60, velocity_px_s=(6.0, 0.0), size_px=40.0)
    turning = np.zeros(len(t), bool)
    turning[22] = True
    phi = labels(t, b, turning, min_move_box=0.2, max_interval_s=3.0)
    # 8 px are 14 frames on: from frame 8 the stretch to the partner reaches the turn at 22.
    assert np.isnan(phi[8:23]).all()
    assert np.isfinite(phi[7]) and np.isfinite(phi[23])


def test_small_moves_missing_detections_and_turns_get_no_label():
    t, b = track(velocity_px_s=(10.0, 0.0))  # 5 px per 0.5 s
    cfg = {"interval_s": 0.5, "max_interval_s": 0.5, "min_move_box": 0.0}
    assert np.isnan(labels(t, b, min_move_px=6.0, **cfg)).all()
    b[10] = np.nan
    turning = np.zeros(len(t), bool)
    turning[30] = True
    phi = labels(t, b, turning, min_move_px=1.0, **cfg)
    assert np.isnan(phi[10]) and np.isnan(phi[5])  # no detection at 10: neither 10 nor 5
    assert np.isnan(phi[25:31]).all()  # a turn at 30 spoils 25..30
    assert np.isfinite(phi[24]) and np.isfinite(phi[31])


def test_bad_shapes_and_empty_input():
    with pytest.raises(ValueError, match="boxes_xyxy_px"):
        box_track_labels(np.arange(3.0), np.zeros((2, 4)), np.zeros(3, bool), OrientLabelConfig())
    empty = box_track_labels(np.zeros(0), np.zeros((0, 4)), np.zeros(0, bool), OrientLabelConfig())
    assert empty.size == 0


def test_max_interval_below_the_interval_is_refused():
    with pytest.raises(ValueError, match="max_interval_s"):
        OrientLabelConfig(interval_s=2.0, max_interval_s=1.0)
    assert OrientLabelConfig(interval_s=2.0).longest_interval_s == 6.0


def test_a_box_that_changes_size_gets_no_label():
    t, b = track()  # 0.1 s frames, labels 0.5 s ahead
    b[20, 3] += 12.0  # something crosses in front for one frame: 30 % taller
    cfg = {"interval_s": 0.5, "max_interval_s": 0.5, "min_move_px": 5, "min_move_box": 0}
    phi = labels(t, b, max_size_ratio=1.2, **cfg)
    assert np.isnan(phi[15:21]).all()  # every interval that spans frame 20
    assert np.isfinite(phi[14]) and np.isfinite(phi[21])
    assert np.isfinite(labels(t, b, max_size_ratio=1.5, **cfg)[15:21]).all()
    b[25] = np.nan  # a frame without a detection does not count as a size change
    assert np.isfinite(labels(t, b, max_size_ratio=1.2, **cfg)[24])


def test_coverage_counts_sectors_and_size_bands():
    phi = np.radians([5.0, 35.0, 40.0, 359.0, np.nan, np.nan])
    sizes = np.array([10.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    boxes = np.stack([np.zeros(6), np.zeros(6), sizes, sizes], axis=1)
    cover = label_coverage(phi, boxes)
    assert cover.per_sector[0] == 1 and cover.per_sector[1] == 2 and cover.per_sector[11] == 1
    assert sum(cover.per_sector) == 4 and cover.fewest == (0, 60)
    assert cover.band_detected == dict.fromkeys(BANDS, 2)
    assert cover.band_labelled == {"far": 2, "middle": 2, "near": 0}
    assert "far/middle/near frames labelled 100%/100%/0%" in cover.summary()


def test_sector_weights_even_out_the_sectors_with_a_floor():
    phi = np.radians(np.r_[np.full(90, 10.0), np.full(30, 100.0), [200.0]])
    w = sector_weights(phi)
    assert w.mean() == pytest.approx(1.0)
    # Sectors 0 and 3 weigh the same in all; the single label counts as 0.2 * 121 / 12 = 2.
    assert w[:90].sum() == pytest.approx(w[90:120].sum())
    assert w[120] == pytest.approx(w[90:120].sum() / 2.0167, rel=1e-3)

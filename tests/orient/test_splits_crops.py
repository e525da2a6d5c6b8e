import numpy as np
import pytest

from camservo.errors import CamservoError
from camservo.orient.crops import square_crop, to_network_input
from camservo.orient.splits import time_splits
from camservo.types import Box


def test_paper_splits_by_time():
    t = np.arange(0, 45 * 60, 1.0)  # 45 minutes at 1 Hz
    s = time_splits(t, test_minutes=5, val_share=0.1)
    assert t[s.test].min() > 40 * 60 - 1 and len(s.test) == 5 * 60
    assert t[s.val].min() > t[s.train].max()  # validation is the end of the rest
    assert len(s.val) == 240 and len(s.train) == 2160
    assert len(set(s.train) | set(s.val) | set(s.test)) == len(t)


def test_scarce_trains_on_the_first_minutes_only():
    t = np.arange(0, 45 * 60, 1.0)
    s = time_splits(t, test_minutes=5, val_share=0.1, scarce_minutes=5)
    assert t[s.train].max() < 5 * 60 and t[s.val].max() < 5 * 60
    assert len(s.train) + len(s.val) == 300 and len(s.test) == 300


def test_unsorted_times_split_by_time_not_position():
    t = np.array([5.0, 1.0, 3.0, 400.0, 2.0])
    s = time_splits(t, test_minutes=1, val_share=0.0)
    assert s.test.tolist() == [3]


def test_empty_and_too_short_recordings_are_clear_errors():
    with pytest.raises(CamservoError, match="no labelled frames"):
        time_splits(np.array([]), 5, 0.1)
    with pytest.raises(CamservoError, match="nothing left to train on"):
        time_splits(np.arange(0, 60, 1.0), 5, 0.1)


def test_square_crop_centres_the_box_and_pads_at_the_edge():
    image = np.zeros((100, 100, 3), np.uint8)
    image[40:60, 45:55] = 255
    crop = square_crop(image, Box(45, 40, 55, 60), margin=0.0, size_px=20)
    assert crop.shape == (20, 20, 3)
    assert crop[:, 5:15].mean() > 200 and crop[:, :4].mean() < 30  # box in the middle
    edge = square_crop(image, Box(0, 0, 10, 10), margin=0.5, size_px=16)
    assert edge.shape == (16, 16, 3)


def test_network_input_is_normalised_rgb_chw():
    crops = np.zeros((2, 8, 8, 3), np.uint8)
    crops[..., 2] = 255  # red in BGR
    x = to_network_input(crops)
    assert x.shape == (2, 3, 8, 8) and x.dtype == np.float32
    assert x[0, 0].mean() == pytest.approx((1 - 0.485) / 0.229, rel=1e-5)


def test_small_sets_get_more_epochs_up_to_min_steps():
    from camservo.orient.config import OrientTrainConfig, epochs_for

    cfg = OrientTrainConfig(epochs=6, min_steps=800)
    assert epochs_for(cfg, 220) == 6  # the full data: 1320 steps already
    assert epochs_for(cfg, 28) == 29  # scarce: 29 * 28 = 812 >= 800
    assert epochs_for(cfg.model_copy(update={"min_steps": 0}), 28) == 6
    assert epochs_for(cfg, 0) == 800  # never divides by zero

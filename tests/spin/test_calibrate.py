import math

import numpy as np
import pytest

from camservo.errors import CamservoError
from camservo.spin.calibrate import calibrate_rotation
from camservo.spin.schema import RotationCalibration, SpinAnnotation, SpinAnnotations


def test_seconds_per_radian_and_spread_from_the_spins():
    box = (10.0, 10.0, 20.0, 20.0)
    spins = [
        SpinAnnotation(first_frame=0, last_frame=100, first_box_xyxy_px=box, last_box_xyxy_px=box),
        SpinAnnotation(
            first_frame=200, last_frame=310, first_box_xyxy_px=box, last_box_xyxy_px=box
        ),
    ]
    ann = SpinAnnotations(image_wh=(64, 64), spins=spins)
    times_s = np.arange(400) * 0.1  # 10 fps: 10 s and 11 s for three turns
    cal = calibrate_rotation(ann, times_s, commanded_omega_radps=2.0, turns=3)
    expected = [10.0 / (6 * math.pi), 11.0 / (6 * math.pi)]
    assert cal.per_spin_s_per_rad == pytest.approx(expected)
    assert cal.s_per_rad == pytest.approx(np.mean(expected))
    assert cal.s_per_rad_std == pytest.approx(np.std(expected, ddof=1))
    assert cal.effective_omega_radps == pytest.approx(1 / np.mean(expected))


BOX = (10.0, 10.0, 20.0, 20.0)
ONE_SPIN = SpinAnnotations(
    image_wh=(64, 64),
    spins=[
        SpinAnnotation(first_frame=2, last_frame=8, first_box_xyxy_px=BOX, last_box_xyxy_px=BOX)
    ],
)


def test_a_spin_whose_first_and_last_frames_share_a_stamp_is_refused_by_name():
    times_s = np.zeros(10)  # the camera stamped every frame alike
    with pytest.raises(CamservoError, match=r"spin 0 \(frames 2 to 8\) is stamped 0 s to 0 s"):
        calibrate_rotation(ONE_SPIN, times_s, commanded_omega_radps=1.5, turns=3)


@pytest.mark.parametrize(
    ("omega", "turns", "match"),
    [
        (1.5, 0, "turns must be a whole number >= 1, got 0"),
        (1.5, -3, "turns must be a whole number >= 1, got -3"),
        (math.nan, 3, "the commanded rate must be a positive number, got nan"),
        (-1.5, 3, "the commanded rate must be a positive number"),
    ],
)
def test_no_turn_model_from_turns_or_a_rate_that_cannot_give_one(omega, turns, match):
    with pytest.raises(CamservoError, match=match):
        calibrate_rotation(ONE_SPIN, np.arange(10) * 0.1, omega, turns)


def test_a_turn_model_with_nan_or_a_negative_rate_cannot_be_written():
    good = calibrate_rotation(ONE_SPIN, np.arange(10) * 0.1, 1.5, 3).model_dump()
    for key, bad in [("s_per_rad", math.nan), ("effective_omega_radps", -1.0)]:
        with pytest.raises(ValueError, match=key):
            RotationCalibration.model_validate({**good, key: bad})

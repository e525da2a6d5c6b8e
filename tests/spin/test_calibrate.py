import math

import numpy as np
import pytest

from camservo.spin.calibrate import calibrate_rotation
from camservo.spin.schema import SpinAnnotation, SpinAnnotations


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

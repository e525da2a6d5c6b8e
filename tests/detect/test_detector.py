import numpy as np
import pytest

from camservo.detect.detector import Detection, Detector, RobotTracker, TwoScaleDetector, letterbox
from camservo.types import Box, Frame


def test_letterbox_pads_centred_with_ultralytics_grey():
    image = np.zeros((48, 64, 3), np.uint8)
    out, scale, (pad_u, pad_v) = letterbox(image, (64, 64))
    assert out.shape == (64, 64, 3) and scale == 1.0 and (pad_u, pad_v) == (0, 8)
    assert (out[:8] == 114).all() and (out[8:56] == 0).all() and (out[56:] == 114).all()


def test_letterbox_scales_down():
    out, scale, pad = letterbox(np.zeros((480, 640, 3), np.uint8), (240, 320))
    assert out.shape == (240, 320, 3) and scale == 0.5 and pad == (0, 0)


def det(u, v, score, size=20):
    return Detection(Box(u, v, u + size, v + size), score)


@pytest.mark.parametrize(
    ("detections", "expected"),
    [([], None), ([det(10, 10, 0.5), det(100, 100, 0.9)], 0.9)],
)
def test_first_choice_is_the_best_score(detections, expected):
    chosen = RobotTracker().choose(detections, 0.0)
    assert (chosen.score if chosen else None) == expected


def test_tracking_keeps_to_the_robot_near_its_last_box():
    tracker = RobotTracker()
    tracker.choose([det(10, 10, 0.8)], 0.0)
    # A better-scoring look-alike far away does not steal the track.
    assert tracker.choose([det(15, 12, 0.6), det(400, 300, 0.95)], 0.1).box.u1 == 15
    # Nothing near: no robot this frame, rather than a jump across the picture.
    assert tracker.choose([det(400, 300, 0.95)], 0.2) is None


def test_the_gate_grows_with_the_time_the_robot_is_unseen():
    """A 20 px box (28 px diagonal): 1.5 diagonals at once, 1.5 + 2 a second unseen."""
    tracker = RobotTracker(min_gate_px=0.0)
    tracker.choose([det(100, 100, 0.8)], 0.0)
    far = det(200, 100, 0.9)  # 100 px on: 3.5 diagonals
    assert tracker.choose([far], 0.5) is None  # 2.5 diagonals: too far to have driven
    assert tracker.choose([far], 0.9) is None
    assert tracker.choose([far], 1.1).box.u1 == 200  # 3.7 diagonals
    # Seen again: the gate is back to its size around the new box.
    assert tracker.choose([det(100, 100, 0.9)], 1.2) is None


@pytest.mark.parametrize("fps", [5.0, 10.0, 30.0])
def test_the_track_is_released_after_forget_s_at_any_frame_rate(fps):
    tracker = RobotTracker(grow_sizes_per_s=0.0, forget_s=2.0)
    tracker.choose([det(10, 10, 0.8)], 0.0)
    released = None
    for k in range(1, int(4 * fps)):
        if tracker.choose([det(400, 300, 0.9)], k / fps) is not None:
            released = k / fps
            break
    assert released == pytest.approx(2.0, abs=1.01 / fps)


class Fixed(Detector):
    def __init__(self, detections):
        self.detections = detections

    def detect(self, frame):
        return list(self.detections)


def test_the_half_scale_pass_adds_only_robots_larger_than_any_drawn():
    near = det(300, 200, 0.7, size=150)  # larger than the 100 px the operator drew at most
    full = Fixed([det(10, 10, 0.9), det(305, 205, 0.4, size=140)])
    half = Fixed([near, det(400, 40, 0.8, size=60), det(12, 10, 0.6)])
    frame = Frame(image_bgr=np.zeros((480, 640, 3), np.uint8), t_s=0.0, index=0)
    found = TwoScaleDetector(full, half, min_half_px=100, iou=0.5).detect(frame)
    # The small box only the half pass saw is dropped; the near robot's two boxes are one.
    assert [(d.box.u1, d.score) for d in found] == [(10, 0.9), (300, 0.7)]
    assert TwoScaleDetector(full, Fixed([]), 100, 0.5).detect(frame) == full.detections

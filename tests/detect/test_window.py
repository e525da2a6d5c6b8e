"""Detection near the last box: same boxes as the whole frame, fallback when unsure."""

import numpy as np

from camservo.detect.detector import Detection, Detector
from camservo.detect.window import WindowedDetector
from camservo.types import Box, Frame


class WhitePixels(Detector):
    """Sees the bounding box of the white pixels of whatever image it is given."""

    def __init__(self):
        self.calls = []

    def detect(self, frame):
        self.calls.append(frame.image_bgr.shape[:2])
        v, u = np.nonzero(frame.image_bgr[..., 0] == 255)
        if u.size == 0:
            return []
        return [Detection(Box(u.min(), v.min(), u.max() + 1.0, v.max() + 1.0), 0.9)]


def frame_with_square(u1, v1, size=20, t_s=0.0):
    image = np.zeros((240, 320, 3), np.uint8)
    image[v1 : v1 + size, u1 : u1 + size] = 255
    return Frame(image, t_s, 0)


def windowed():
    whole, window = WhitePixels(), WhitePixels()
    return WindowedDetector(whole, window, window_px=64), whole, window


def test_second_frame_is_searched_in_a_window_with_boxes_in_frame_pixels():
    det, whole, window = windowed()
    first = det.detect(frame_with_square(100, 80))
    second = det.detect(frame_with_square(104, 83))
    assert first[0].box.xyxy_px == (100, 80, 120, 100)
    assert second[0].box.xyxy_px == (104, 83, 124, 103)
    assert whole.calls == [(240, 320)] and window.calls == [(64, 64)]
    assert (det.window_hits, det.whole_frame_runs) == (1, 1)


def test_a_robot_cut_by_the_window_edge_is_searched_in_the_whole_frame():
    det, whole, _ = windowed()
    det.detect(frame_with_square(100, 80))
    found = det.detect(frame_with_square(135, 80))  # now reaches past the window's right edge
    assert found[0].box.xyxy_px == (135, 80, 155, 100)
    assert len(whole.calls) == 2


def test_window_at_the_image_edge_is_trusted_there():
    det, whole, _ = windowed()
    det.detect(frame_with_square(0, 0))
    found = det.detect(frame_with_square(0, 1))
    assert found[0].box.xyxy_px == (0, 1, 20, 21) and len(whole.calls) == 1


def test_nothing_in_the_window_falls_back_to_the_whole_frame():
    det, whole, _ = windowed()
    det.detect(frame_with_square(100, 80))
    found = det.detect(frame_with_square(250, 200))  # jumped far away
    assert found[0].box.xyxy_px == (250, 200, 270, 220) and len(whole.calls) == 2
    det.detect(Frame(np.zeros((240, 320, 3), np.uint8), 1.0, 1))
    assert det.last is None  # lost: the next frame is searched whole again


class Scripted(Detector):
    """Returns the same detections, in its own image's pixels, for any image."""

    def __init__(self, detections):
        self.detections, self.calls = detections, 0

    def detect(self, frame):
        self.calls += 1
        return self.detections


def test_something_else_cut_by_the_window_edge_is_dropped_not_searched_whole():
    whole = WhitePixels()
    window = Scripted([Detection(Box(22, 22, 42, 42), 0.95), Detection(Box(0, 5, 10, 25), 0.3)])
    det = WindowedDetector(whole, window, window_px=64)
    det.detect(frame_with_square(100, 80))  # window origin: (78, 58)
    found = det.detect(frame_with_square(100, 80))
    assert [d.box.xyxy_px for d in found] == [(100, 80, 120, 100)]
    assert len(whole.calls) == 1 and det.window_hits == 1


def test_a_cut_box_nearer_the_last_one_than_any_whole_box_is_searched_whole():
    whole = WhitePixels()
    window = Scripted([Detection(Box(44, 22, 64, 42), 0.95), Detection(Box(4, 4, 14, 14), 0.3)])
    det = WindowedDetector(whole, window, window_px=64)
    det.detect(frame_with_square(100, 80))
    det.detect(frame_with_square(100, 80))
    assert len(whole.calls) == 2


def test_a_faint_box_in_the_window_is_checked_against_the_whole_frame():
    """The office_2 latch: a false box the window keeps finding while the robot drives off."""
    faint = Scripted([Detection(Box(22, 22, 42, 42), 0.5)])  # a chair back, where the last box was
    det = WindowedDetector(WhitePixels(), faint, window_px=64, sure_score=0.6)
    det.detect(frame_with_square(100, 80))
    found = det.detect(frame_with_square(200, 150))  # the robot, seen whole at 0.9
    assert max(found, key=lambda d: d.score).box.xyxy_px == (200, 150, 220, 170)
    assert det.last.xyxy_px == (200, 150, 220, 170) and det.whole_frame_runs == 2

    latched = WindowedDetector(WhitePixels(), faint, window_px=64)  # no sure score
    latched.detect(frame_with_square(100, 80))
    assert latched.detect(frame_with_square(200, 150))[0].score == 0.5

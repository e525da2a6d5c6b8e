"""Detection in a window around the last box, with the whole frame as the fallback.

The detector learns from crops of full-resolution frames, so the robot has the same size
in a window around its last box as in the whole frame. The window is 2.8 times the
robot's size (224 px for the built-in robot at 640x480): YOLO on it instead of the
640x480 frame costs about a sixth. Whenever the window
shows no robot, or the robot touches the window's edge (it may be cut off), or its best
box scores under sure_score, the same frame is searched whole. The last rule keeps the
window from holding on to something that is not the robot: in office_2 a faint false
box on a chair (score about 0.5) took over once the robot was briefly hard to see, and
the window kept finding it while the robot drove out of the geofence.
"""

from __future__ import annotations

import numpy as np

from camservo.detect.detector import Detection, Detector
from camservo.types import Box, Frame

EDGE_PX = 2.0  # a box this close to a window edge that is not the image's may be cut off


class WindowedDetector(Detector):
    def __init__(
        self, whole: Detector, window: Detector, window_px: int, sure_score: float = 0.0
    ) -> None:
        self.whole, self.window, self.window_px = whole, window, window_px
        self.sure_score = sure_score
        self.last: Box | None = None
        self.window_hits = self.whole_frame_runs = 0

    def reset(self) -> None:
        self.last = None

    @property
    def class_names(self) -> tuple[str, ...]:
        return self.whole.class_names

    def _window_origin(self, frame: Frame, centre_px: tuple[float, float]) -> tuple[int, int]:
        w, h = frame.size_wh
        size = self.window_px
        u0 = int(np.clip(round(centre_px[0] - size / 2), 0, max(w - size, 0)))
        v0 = int(np.clip(round(centre_px[1] - size / 2), 0, max(h - size, 0)))
        return u0, v0

    def _in_window(self, frame: Frame) -> list[Detection] | None:
        """Detections in the window around the last box, or None when they cannot be trusted.

        Only the robot's own box decides: a faint box of something else cut by the window's
        edge is dropped (it is outside the robot's neighbourhood anyway), since searching the
        whole frame for it costs five windows.
        """
        assert self.last is not None
        u0, v0 = self._window_origin(frame, self.last.centre_px)
        size = self.window_px
        sub = frame.image_bgr[v0 : v0 + size, u0 : u0 + size]
        found = self.window.detect(Frame(image_bgr=sub, t_s=frame.t_s, index=frame.index))
        w, h = frame.size_wh
        whole, cut = [], []
        for d in found:
            u1, v1, u2, v2 = d.box.xyxy_px
            at_edge = (
                (u1 < EDGE_PX and u0 > 0)
                or (v1 < EDGE_PX and v0 > 0)
                or (u2 > sub.shape[1] - EDGE_PX and u0 + sub.shape[1] < w)
                or (v2 > sub.shape[0] - EDGE_PX and v0 + sub.shape[0] < h)
            )
            shifted = Detection(Box(u1 + u0, v1 + v0, u2 + u0, v2 + v0), d.score, d.cls)
            (cut if at_edge else whole).append(shifted)
        if not whole or max(d.score for d in whole) < self.sure_score:
            return None
        nearest_px = min(self._distance_to_last_px(d) for d in whole)
        if any(self._distance_to_last_px(d) < nearest_px for d in cut):
            return None  # the box nearest the robot's last one is cut off: it may be the robot
        return whole

    def _distance_to_last_px(self, d: Detection) -> float:
        assert self.last is not None
        (u, v), (lu, lv) = d.box.centre_px, self.last.centre_px
        return float(np.hypot(u - lu, v - lv))

    def detect(self, frame: Frame) -> list[Detection]:
        found = self._in_window(frame) if self.last is not None else None
        if found is None:
            found = self.whole.detect(frame)
            self.whole_frame_runs += 1
        else:
            self.window_hits += 1
        best = max(found, key=lambda d: d.score, default=None)
        self.last = best.box if best is not None else None
        return found

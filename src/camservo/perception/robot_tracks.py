"""Every robot in the picture from frame to frame: Ultralytics' ByteTrack on the boxes.

(`camservo.detect.detector.RobotTracker` is the one-robot form: it picks the box of the
one robot that is driven.) Why Ultralytics' ByteTrack: it ships with the detector
camservo already runs (one vision stack; supervision's tracker would bring
opencv-python, which clashes with the headless OpenCV), it is maintained, and its second
association keeps a track on the low-score boxes of a robot half hidden by a person. It
uses no appearance model, and needs none: identical robots look the same, so appearance
could not tell them apart. Which track is which robot is settled by asking a robot to
move and watching which box answers (camservo.fleet.identify).

A track's id is the tracker's own, new for every track it starts; two robots that cross
or touch may swap ids or get new ones. That is the ambiguity the identification handles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from ultralytics.trackers.byte_tracker import BYTETracker

from camservo.detect.detector import Detection
from camservo.errors import CamservoError
from camservo.perception.config import TrackerConfig
from camservo.types import Box


@dataclass(frozen=True)
class Track:
    """One tracked robot in this frame: its track id, this frame's box, score and class
    (the robot model, with a detector of several), and the index of the detection it was
    matched to."""

    track_id: int
    box: Box
    score: float
    detection: int
    cls: int = 0


class _Boxes:
    """Detections in the array form ByteTrack reads (conf, cls, xywh; boolean indexing)."""

    def __init__(self, xywh: np.ndarray, conf: np.ndarray, cls: np.ndarray) -> None:
        self.xywh, self.conf, self.cls = xywh, conf, cls

    @classmethod
    def of(cls, detections: list[Detection]) -> _Boxes:
        xywh = np.array(
            [[*d.box.centre_px, d.box.width_px, d.box.height_px] for d in detections],
            dtype=np.float32,
        ).reshape(-1, 4)
        conf = np.array([d.score for d in detections], dtype=np.float32)
        classes = np.array([d.cls for d in detections], dtype=np.float32)
        return cls(xywh, conf, classes)

    def __len__(self) -> int:
        return len(self.conf)

    def __getitem__(self, index) -> _Boxes:
        return _Boxes(self.xywh[index], self.conf[index], self.cls[index])


class MultiRobotTracker:
    """Tracks of every robot box, fed one frame's detections at a time, in order."""

    def __init__(self, cfg: TrackerConfig, fps: float) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise CamservoError(f"tracker: fps must be a positive number, got {fps}")
        self.cfg, self.fps = cfg, fps
        self._tracker = BYTETracker(self._args())

    def _args(self) -> SimpleNamespace:
        c = self.cfg
        return SimpleNamespace(
            tracker_type="bytetrack",
            track_high_thresh=c.high_score,
            track_low_thresh=c.low_score,
            new_track_thresh=c.new_track_score,
            track_buffer=max(1, round(c.lost_s * self.fps)),
            match_thresh=c.match_cost,
            fuse_score=c.fuse_score,
        )

    def update(self, detections: list[Detection]) -> list[Track]:
        """This frame's tracks; a robot not matched this frame has none (its track is kept
        for lost_s, and picks up again under its id when a box matches it)."""
        rows = self._tracker.update(_Boxes.of(detections))
        tracks = []
        for *_xyxy, track_id, score, _cls, index in rows:
            d = detections[int(index)]  # the detector's own box, not the Kalman's
            tracks.append(Track(int(track_id), d.box, float(score), int(index), d.cls))
        return tracks

    def reset(self) -> None:
        self._tracker = BYTETracker(self._args())

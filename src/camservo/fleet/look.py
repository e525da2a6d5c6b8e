"""What every track shows in a frame: the detector's boxes, tracked, and each box's
heading where the heading network is sure of it."""

from __future__ import annotations

from camservo.detect.detector import Detector
from camservo.fleet.identify import Seen
from camservo.orient.estimator import OrientationEstimator
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.types import Frame


class TrackLook:
    """A `Look` (camservo.fleet.identify): detect, track, and estimate each track's
    heading in one batch, with the network's confidence (each user has its own bar)."""

    def __init__(
        self,
        detector: Detector,
        tracker: MultiRobotTracker,
        estimator: OrientationEstimator | None = None,
    ) -> None:
        self.detector, self.tracker, self.estimator = detector, tracker, estimator

    def __call__(self, frame: Frame) -> dict[int, Seen]:
        tracks = self.tracker.update(self.detector.detect(frame))
        if self.estimator is None or not tracks:
            return {t.track_id: Seen(t.box, score=t.score) for t in tracks}
        headings = self.estimator.estimate_batch(frame, [t.box for t in tracks])
        return {
            t.track_id: Seen(t.box, phi, t.score, confidence)
            for t, (phi, confidence) in zip(tracks, headings, strict=True)
        }

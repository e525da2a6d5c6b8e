"""What every track shows in a frame: the detector's boxes, tracked, and each box's
heading where the heading network is sure of it."""

from __future__ import annotations

from collections.abc import Mapping

from camservo.detect.detector import Detector
from camservo.errors import CamservoError
from camservo.fleet.identify import Seen
from camservo.orient.estimator import OrientationEstimator
from camservo.perception.robot_tracks import MultiRobotTracker, Track
from camservo.types import Frame


class TrackLook:
    """A `Look` (camservo.fleet.identify): detect, track, and estimate each track's
    heading in one batch per model, with the network's confidence (each user has its
    own bar).

    A detector that learned several robot models names each track's model (its class),
    and each model's heading network serves its tracks (by_model; a model without one
    of its own: estimator). A detector of one class names none.
    """

    def __init__(
        self,
        detector: Detector,
        tracker: MultiRobotTracker,
        estimator: OrientationEstimator | None = None,
        by_model: Mapping[str, OrientationEstimator] | None = None,
    ) -> None:
        self.detector, self.tracker, self.estimator = detector, tracker, estimator
        self.by_model = dict(by_model or {})
        names = detector.class_names
        self.models: tuple[str, ...] | None = names if len(names) > 1 else None
        unknown = sorted(set(self.by_model) - set(names if self.models else ()))
        if unknown:
            raise CamservoError(
                f"a heading network for {unknown[0]!r}, but the detector's models are "
                f"{list(names)}: train the detector again (camservo train detector)"
            )

    def model_of(self, track: Track) -> str | None:
        if self.models is None or not 0 <= track.cls < len(self.models):
            return None
        return self.models[track.cls]

    def __call__(self, frame: Frame) -> dict[int, Seen]:
        tracks = self.tracker.update(self.detector.detect(frame))
        groups: dict[str | None, list[Track]] = {}
        for t in tracks:
            groups.setdefault(self.model_of(t), []).append(t)
        seen = {}
        for model, group in groups.items():
            estimator = self.by_model.get(model, self.estimator)  # None: one class
            if estimator is None:
                seen |= {t.track_id: Seen(t.box, score=t.score, model=model) for t in group}
                continue
            headings = estimator.estimate_batch(frame, [t.box for t in group])
            for t, (phi, confidence) in zip(group, headings, strict=True):
                seen[t.track_id] = Seen(t.box, phi, t.score, confidence, model)
        return seen

"""Perception: the detector's box of the robot and the estimator's heading, per frame.

The tracker keeps the robot's identity when other robot-like things are detected (people,
another robot): a box where the robot can be wins over a more confident one elsewhere.
"""

from __future__ import annotations

from camservo.detect.detector import Detection, Detector, RobotTracker
from camservo.geometry import robot_point_px
from camservo.orient.estimator import OrientationEstimator
from camservo.types import Frame, RobotPose


class Perception:
    def __init__(
        self,
        detector: Detector,
        estimator: OrientationEstimator,
        tracker: RobotTracker | None = None,
        point: str = "centre",
    ) -> None:
        self.detector, self.estimator = detector, estimator
        self.tracker = tracker or RobotTracker()
        self.point = point

    def reset(self) -> None:
        """A new run: no memory of where the robot was."""
        self.tracker = RobotTracker()
        self.detector.reset()

    def observe(self, frame: Frame) -> RobotPose | None:
        """The robot's pose in this frame, or None when it is not seen."""
        chosen = self.tracker.choose(self.detector.detect(frame), frame.t_s)
        if chosen is None:
            return None
        phi, confidence = self.estimator.estimate(frame, chosen.box)
        u, v = robot_point_px(chosen.box, self.point)
        return RobotPose(
            u_px=u,
            v_px=v,
            phi_rad=phi,
            box=chosen.box,
            t_s=frame.t_s,
            detection_score=chosen.score,
            heading_confidence=confidence,
        )


class PerceptionDetector(Detector):
    """A Perception's box as a Detector: the GUI's perception hook (`--perception`)
    stands in for the trained models in every step that drives, the wander's detector
    included, so a test can wander the simulator without a trained YOLO."""

    def __init__(self, perception: Perception) -> None:
        self.perception = perception

    def detect(self, frame: Frame) -> list[Detection]:
        pose = self.perception.observe(frame)
        return [] if pose is None else [Detection(pose.box, pose.detection_score)]

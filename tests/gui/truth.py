"""TEST ONLY: the simulator's truth and a perception reading it (benchmarks.sim_truth),
and a look at every robot's true box for the fleet step."""

from benchmarks.sim_truth import SimTruth, TruthPerception

from camservo.detect.detector import Detection
from camservo.fleet.identify import Seen
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.types import Box

__all__ = ["ServedTruthLook", "SimTruth", "TruthPerception"]


class ServedTruthLook:
    """ByteTrack on the served simulator's newest true box of every robot, each with its
    true image heading (a perfect eye for several robots)."""

    def __init__(self, truth: SimTruth, fps: float = 10.0) -> None:
        self.truth = truth
        self.tracker = MultiRobotTracker(TrackerConfig(), fps)

    def __call__(self, frame) -> dict[int, Seen]:
        latest = self.truth.latest() or {}
        robots = [r for r in latest.get("robots", []) if r["box_xyxy_px"] is not None]
        boxes = [Box.from_xyxy(r["box_xyxy_px"]) for r in robots]
        tracks = self.tracker.update([Detection(b, 0.9) for b in boxes])
        return {
            t.track_id: Seen(t.box, robots[t.detection]["phi_image_rad"], 0.9, 0.95) for t in tracks
        }

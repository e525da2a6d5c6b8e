"""Test code for several robots: a perfect eye on the simulator's truth (a SimCamera's
every robot's truth), and paths read from the true boxes (as the simulated operator
would draw them)."""

import math

from camservo.control.path import ImagePath
from camservo.detect.detector import Detection
from camservo.fleet.identify import Seen
from camservo.geometry import box_size_px
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker


class TruthLook:
    """ByteTrack on the true boxes, each track's true heading beside it (or none)."""

    def __init__(self, eye, headings=True, fps=10.0):
        self.eye, self.headings = eye, headings
        self.tracker = MultiRobotTracker(TrackerConfig(), fps)
        self.truth_of_track = {}

    def __call__(self, frame):
        named = [
            (n, t) for n, t in self.eye.last_truths_for_evaluation.items() if t.box is not None
        ]
        tracks = self.tracker.update([Detection(t.box, 0.9) for _, t in named])
        seen = {}
        for track in tracks:
            name, truth = named[track.detection]
            self.truth_of_track[track.track_id] = (name, truth)
            phi = truth.phi_image_rad if self.headings else None
            seen[track.track_id] = Seen(track.box, phi, 0.9)
        return seen


def truth_path(sim, eye, name, corners_m):
    """The image path of a robot's taped corners: its true box's centre on each."""
    points, sizes = [], []
    for k, (x, y) in enumerate(corners_m):
        nx, ny = corners_m[min(k + 1, len(corners_m) - 1)]
        px, py = corners_m[max(k - 1, 0)]
        yaw = math.atan2(ny - py, nx - px)
        sim.place_robot(x, y, yaw, name)
        eye.read()
        box = eye.last_truths_for_evaluation[name].box
        points.append(box.centre_px)
        sizes.append(box_size_px(box))
    w, h = sim.camera.width_px, sim.camera.height_px
    return ImagePath(image_wh=(w, h), corners_px=points, robot_size_px=sum(sizes) / len(sizes))

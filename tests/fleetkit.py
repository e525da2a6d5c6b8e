"""Test code for several robots: a perfect eye on the simulator's truth, and paths read
from the true boxes (as the simulated operator would draw them)."""

import math

from camservo.control.path import ImagePath
from camservo.detect.detector import Detection
from camservo.fleet.identify import Seen
from camservo.geometry import box_size_px
from camservo.io.base import FrameSource
from camservo.perception.config import TrackerConfig
from camservo.perception.robot_tracks import MultiRobotTracker
from camservo.types import Frame


class TruthEye(FrameSource):
    """The simulator's frames, keeping every robot's truth of the last one."""

    def __init__(self, sim):
        self.sim, self.truths = sim, {}

    def read(self):
        index, render = self.sim.capture()
        self.truths = render.truths
        return Frame(render.image_bgr, self.sim.t_s, index)

    def now_s(self):
        return self.sim.now_s()


class TruthLook:
    """ByteTrack on the true boxes, each track's true heading beside it (or none)."""

    def __init__(self, eye, headings=True, fps=10.0):
        self.eye, self.headings = eye, headings
        self.tracker = MultiRobotTracker(TrackerConfig(), fps)
        self.truth_of_track = {}

    def __call__(self, frame):
        named = [(n, t) for n, t in self.eye.truths.items() if t.box is not None]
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
        box = eye.truths[name].box
        points.append(box.centre_px)
        sizes.append(box_size_px(box))
    w, h = sim.camera.width_px, sim.camera.height_px
    return ImagePath(image_wh=(w, h), corners_px=points, robot_size_px=sum(sizes) / len(sizes))

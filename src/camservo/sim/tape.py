"""Taped tracks, as in the paper's autonomy trials (section V-B).

A person tapes the track's corners on the floor, carries the robot to each, and reads
its detected box: those image points are the path. Ground truth measures the cross-track
error of a run in metres against the taped track, for evaluation only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ValidationError

from camservo.config import describe_validation_error
from camservo.control.path import ImagePath
from camservo.detect.detector import Detector, RobotTracker
from camservo.errors import CamservoError
from camservo.geometry import box_size_px, distance_to_polyline, robot_point_px
from camservo.io.base import FrameSource
from camservo.sim.world import Simulation
from camservo.types import Frame

Point = tuple[float, float]


def taped_track(
    drive_area: tuple[float, float, float, float], inset: float = 0.15, depth: float = 1.0
) -> list[Point]:
    """A U of three straight segments inside the drive area: the trials' ground corners.

    depth < 1 keeps the U's far side that share of the way from its near side to the
    inset far edge (the camera looks along +y), for rooms whose far field the heading
    network does not know well enough."""
    x_lo, y_lo, x_hi, y_hi = drive_area
    mx, my = inset * (x_hi - x_lo), inset * (y_hi - y_lo)
    near, far = y_lo + my, y_hi - my
    far = near + depth * (far - near)
    return [(x_lo + mx, near), (x_hi - mx, near), (x_hi - mx, far), (x_lo + mx, far)]


def yaw_towards(a: Point, b: Point) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def path_from_taped_corners(
    sim: Simulation,
    camera: FrameSource,
    detector: Detector,
    corners_m: list[Point],
    point: str,
    robot: str | None = None,
) -> ImagePath:
    """The robot put on each corner and its detected box read: facing along the segment
    it arrives by, and at the inner corners also facing the one it leaves by (the box
    moves when the robot turns on the spot; ImagePath.leaving_px). The path keeps the
    mean box size of these readings (the plain controller's one scale) as robot_size_px.

    robot: which of several robots (by name; the first by default). The person who
    carried it knows which box is theirs: the one on its true box (camera: a SimCamera)."""
    sizes: list[float] = []

    def read(k: int, towards: Point, away_from: Point) -> tuple[float, float]:
        corner = corners_m[k]
        sim.place_robot(corner[0], corner[1], yaw_towards(away_from, towards), robot)
        frame: Frame = camera.read()
        detections = detector.detect(frame)
        if robot is None:
            chosen = RobotTracker().choose(detections, frame.t_s)
        else:
            true_box = camera.last_truths_for_evaluation[robot].box
            chosen = max(
                (d for d in detections if true_box is not None and d.box.iou(true_box) >= 0.5),
                key=lambda d: d.box.iou(true_box),
                default=None,
            )
        if chosen is None:
            raise CamservoError(f"the detector does not see the robot on taped corner {k} {corner}")
        sizes.append(box_size_px(chosen.box))
        return robot_point_px(chosen.box, point)

    n = len(corners_m)
    arriving = [read(0, corners_m[1], corners_m[0])]
    arriving += [read(k, corners_m[k], corners_m[k - 1]) for k in range(1, n)]
    leaving = [read(k, corners_m[k + 1], corners_m[k]) for k in range(1, n - 1)]
    w, h = sim.camera.width_px, sim.camera.height_px
    try:
        return ImagePath(
            image_wh=(w, h),
            corners_px=arriving,
            leaving_px=leaving,
            robot_size_px=float(np.mean(sizes)),
        )
    except ValidationError as err:
        raise CamservoError(
            f"the boxes the detector read at the taped corners make no path "
            f"({describe_validation_error(err)}): it does not find the robot reliably"
        ) from err


def ground_cross_track_m(x_m: float, y_m: float, corners_m: list[Point]) -> float:
    """Distance on the floor from the robot to the nearest point of the taped track."""
    return distance_to_polyline((x_m, y_m), corners_m)


@dataclass(frozen=True)
class TrackRun:
    """A run measured on the floor against the taped track (evaluation only)."""

    t_s: np.ndarray  # per frame
    xy_m: np.ndarray  # (N, 2) the robot's true ground position, for evaluation
    xte_m: np.ndarray  # per frame, against the taped track
    end_error_m: float  # from the last taped corner, where it stopped
    phi_true_rad: np.ndarray | None = None  # per frame, the true image heading
    visible_fraction: np.ndarray | None = None  # per frame, of the robot's silhouette

    @property
    def max_xte_m(self) -> float:
        return float(self.xte_m.max()) if self.xte_m.size else math.nan

    @property
    def mean_xte_m(self) -> float:
        return float(self.xte_m.mean()) if self.xte_m.size else math.nan


def measure_on_track(truths: list, corners_m: list[Point]) -> TrackRun:
    """The run's true ground positions (GroundTruth per frame) against the taped track."""
    t_s = np.array([t.t_s for t in truths])
    xy_m = np.array([(t.x_m, t.y_m) for t in truths]).reshape(-1, 2)
    xte = np.array([ground_cross_track_m(x, y, corners_m) for x, y in xy_m])
    end = math.dist(tuple(xy_m[-1]), corners_m[-1]) if len(xy_m) else math.nan
    phi = np.array([t.phi_image_rad for t in truths])
    visible = np.array([t.visible_fraction for t in truths])
    return TrackRun(t_s, xy_m, xte, end, phi, visible)

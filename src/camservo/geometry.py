"""Image geometry shared by the stages: checks of drawn points, the robot's point and size."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from camservo.errors import CamservoError
from camservo.types import Box, Frame, Twist

# A camera just opened (an RTSP stream connecting, a simulator's first render) may take
# this long for its first frame; a step that gets none cannot run anyway.
FIRST_FRAME_TIMEOUT_S = 10.0

# The most points a drawn geofence or path may have. The page thins a freehand stroke to
# gui.max_points (200 by default); a file five times that is still drawn by hand, and it
# keeps the geofence's crossing check (every pair of edges) to milliseconds.
MAX_DRAWING_POINTS = 1000


def check_image_points(
    name: str, points: list[tuple[float, float]], image_wh: tuple[int, int], at_least: int
) -> None:
    """Raise ValueError naming the field when points are too few or too many, not finite
    or off the image."""
    if len(points) < at_least:
        raise ValueError(f"{name} needs at least {at_least} points, got {len(points)}")
    if len(points) > MAX_DRAWING_POINTS:
        raise ValueError(
            f"{name} has {len(points)} points, at most {MAX_DRAWING_POINTS}: a drawing "
            "needs its corners, not every pixel of a stroke"
        )
    if not all(math.isfinite(c) for p in points for c in p):
        raise ValueError(f"{name} has a coordinate that is not a finite number")
    w, h = image_wh
    for k, (u, v) in enumerate(points):
        if not (0 <= u <= w and 0 <= v <= h):
            raise ValueError(f"{name} point {k} ({u}, {v}) lies outside the {w}x{h} image")


def robot_point_px(box: Box, point: str) -> tuple[float, float]:
    """The point of the box that stands for the robot (centre or bottom centre)."""
    return box.centre_px if point == "centre" else box.bottom_centre_px


def box_size_px(box: Box) -> float:
    """The robot's apparent size: the geometric mean of the box's sides."""
    return math.sqrt(box.width_px * box.height_px)


def distance_to_polyline(p: tuple[float, float], corners: list[tuple[float, float]]) -> float:
    """Euclidean distance from a point to the nearest point of a polyline (any one unit)."""
    q = np.asarray(p, dtype=float)
    best = math.inf
    for a, b in itertools.pairwise(np.asarray(corners, dtype=float)):
        d = b - a
        s = float(np.clip(np.dot(q - a, d) / np.dot(d, d), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(q - (a + s * d))))
    return best


class _Camera(Protocol):
    def read_within(self, timeout_s: float) -> Frame | None: ...


class _Robot(Protocol):
    def stop(self) -> Twist: ...


def check_drawing(
    what: str,
    source: str | Path,
    drawn_wh: Sequence[int],
    points: Sequence[Sequence[float]],
    picture_wh: Sequence[int],
) -> None:
    """The one check of a drawing (geofence, path) against the camera's picture, for the
    page and for every step that moves the robot: a one-line CamservoError naming `what`,
    its file (or origin) and both sizes unless it was drawn on a picture of picture_wh
    and all its points lie in it. On another picture size its pixels mean other places on
    the floor, and a robot kept inside them would not be kept inside the drawn area."""
    dw, dh = (int(x) for x in drawn_wh)
    pw, ph = (int(x) for x in picture_wh)
    if (dw, dh) != (pw, ph):
        raise CamservoError(
            f"{what} {str(source)!r} was drawn on a {dw}x{dh} picture; the camera's is "
            f"{pw}x{ph}: draw it again"
        )
    for k, (u, v) in enumerate(points):
        if not (0 <= u <= pw and 0 <= v <= ph):
            raise CamservoError(
                f"{what} {str(source)!r}: point {k} ({u:g}, {v:g}) lies outside the camera's "
                f"{pw}x{ph} picture"
            )


def check_drawing_on_camera(
    what: str,
    source: str | Path,
    drawn_wh: Sequence[int],
    points: Sequence[Sequence[float]],
    camera: _Camera,
    robot: _Robot,
) -> None:
    """check_drawing against the size of the camera's next frame, before a step moves the
    robot; the robot is sent a stop when the drawing (or the camera) is refused."""
    try:
        try:
            frame = camera.read_within(FIRST_FRAME_TIMEOUT_S)
        except StopIteration:
            raise CamservoError("camera: the source ended before its first frame") from None
        if frame is None:
            raise CamservoError(f"camera: no frame within {FIRST_FRAME_TIMEOUT_S:g} s")
        check_drawing(what, source, drawn_wh, points, frame.size_wh)
    except CamservoError:
        robot.stop()
        raise

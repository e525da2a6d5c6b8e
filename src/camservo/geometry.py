"""Image geometry shared by the stages: checks of drawn points, the robot's point and size."""

from __future__ import annotations

import itertools
import math

import numpy as np

from camservo.types import Box


def check_image_points(
    name: str, points: list[tuple[float, float]], image_wh: tuple[int, int], at_least: int
) -> None:
    """Raise ValueError naming the field when points are too few, not finite or off the image."""
    if len(points) < at_least:
        raise ValueError(f"{name} needs at least {at_least} points, got {len(points)}")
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

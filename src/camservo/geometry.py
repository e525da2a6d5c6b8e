"""Checks shared by everything drawn on the camera picture (geofences, paths)."""

from __future__ import annotations

import math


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

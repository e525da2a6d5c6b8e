"""A geofence drawn on the camera picture: a simple polygon in image pixels.

{"schema": "camservo.geofence", "version": 1, "image_wh": [640, 480],
 "polygon_px": [[100, 400], [540, 400], [460, 150], [180, 150]]}
"""

from __future__ import annotations

from functools import cached_property
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.geometry import check_image_points

_ROWS = 256  # edges compared with all others at once: 256 x n arrays, a few MB


def _cross(ox: np.ndarray, oy: np.ndarray, ax, ay, bx, by) -> np.ndarray:
    """z of (a - o) x (b - o): its sign says on which side of o -> a the point b lies."""
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


def self_crossing(points: list[tuple[float, float]]) -> tuple[int, int] | None:
    """The first pair (i, j), i < j, of non-adjacent edges that cross or touch, or None for
    a simple polygon. Edge i runs from point i to point i + 1 (the last back to the first).

    Every pair of edges is compared, in numpy blocks of rows: 4000 points take a fraction
    of a second (the crossing test itself, not a loop in Python, is what scales)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(p)
    ax, ay = p[:, 0], p[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    lo_x, hi_x = np.minimum(ax, bx), np.maximum(ax, bx)
    lo_y, hi_y = np.minimum(ay, by), np.maximum(ay, by)
    j = np.arange(n)
    for start in range(0, n, _ROWS):
        i = np.arange(start, min(start + _ROWS, n))[:, None]
        # Only j >= i + 2 (j = i + 1 shares a corner), and the last edge meets the first.
        pairs = (j >= i + 2) & ~((i == 0) & (j == n - 1))
        pairs &= (lo_x <= hi_x[i]) & (lo_x[i] <= hi_x) & (lo_y <= hi_y[i]) & (lo_y[i] <= hi_y)
        if not pairs.any():
            continue
        a_side = _cross(ax[i], ay[i], bx[i], by[i], ax, ay)
        b_side = _cross(ax[i], ay[i], bx[i], by[i], bx, by)
        c_side = _cross(ax, ay, bx, by, ax[i], ay[i])
        d_side = _cross(ax, ay, bx, by, bx[i], by[i])
        # Each edge's ends on both sides of (or on) the other's line; with the boxes
        # overlapping this also finds collinear edges that overlap.
        hits = pairs & (a_side * b_side <= 0) & (c_side * d_side <= 0)
        if hits.any():
            row, col = np.argwhere(hits)[0]
            return int(i[row, 0]), int(col)
    return None


class Geofence(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    schema_name: Literal["camservo.geofence"] = Field("camservo.geofence", alias="schema")
    version: Literal[1] = 1
    image_wh: tuple[int, int]
    polygon_px: list[tuple[float, float]]

    @model_validator(mode="after")
    def _check(self) -> Geofence:
        pts = self.polygon_px
        check_image_points("polygon_px", pts, self.image_wh, at_least=3)
        crossing = self_crossing(pts)
        if crossing is not None:
            raise ValueError(f"polygon_px crosses itself (edges {crossing[0]} and {crossing[1]})")
        if abs(cv2.contourArea(self._contour)) < 1.0:
            raise ValueError("polygon_px encloses no area")
        return self

    @cached_property
    def _contour(self) -> np.ndarray:
        return np.array(self.polygon_px, dtype=np.float32).reshape(-1, 1, 2)

    def signed_distance_px(self, u: float, v: float) -> float:
        """Distance to the boundary: positive inside, negative outside."""
        return float(cv2.pointPolygonTest(self._contour, (float(u), float(v)), True))

    def contains(self, u: float, v: float) -> bool:
        return self.signed_distance_px(u, v) >= 0.0

    @property
    def centroid_px(self) -> tuple[float, float]:
        m = cv2.moments(self._contour)
        return m["m10"] / m["m00"], m["m01"] / m["m00"]

"""A geofence drawn on the camera picture: a simple polygon in image pixels.

{"schema": "camservo.geofence", "version": 1, "image_wh": [640, 480],
 "polygon_px": [[100, 400], [540, 400], [460, 150], [180, 150]]}
"""

from __future__ import annotations

from functools import cached_property
from typing import Literal

import cv2
import numpy as np
from matplotlib.path import Path as MplPath
from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.geometry import check_image_points


def self_crossing(points: list[tuple[float, float]]) -> tuple[int, int] | None:
    """The first pair of non-adjacent edges that cross, or None for a simple polygon."""
    n = len(points)
    edges = [MplPath([points[i], points[(i + 1) % n]]) for i in range(n)]
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # the first and last edges share a corner
            if edges[i].intersects_path(edges[j], filled=False):
                return i, j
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

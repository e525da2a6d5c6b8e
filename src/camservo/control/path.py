"""An image-space path: a polyline of corners in pixels, and the geometry of following it.

{"schema": "camservo.path", "version": 1, "image_wh": [640, 480],
 "corners_px": [[120, 400], [500, 390], [430, 180]]}

Straight lines on the ground project to straight lines in the picture (up to mild lens
distortion), so following these segments in the image follows the ground track whose
corners they are.

The point that stands for the robot moves a little in the picture when the robot turns
on the spot (the box of a body seen from above at an angle is not centred on its
wheels). A path read by placing the robot on taped corners can therefore say, for each
inner corner, where that point is once the robot faces the next segment
(`leaving_px`): segment k then runs from there to the next corner as read when
arriving, which is where the point really is on each straight run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.angles import image_heading
from camservo.geometry import check_image_points, distance_to_polyline

MIN_SEGMENT_PX = 2.0


class ImagePath(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    schema_name: Literal["camservo.path"] = Field("camservo.path", alias="schema")
    version: Literal[1] = 1
    image_wh: tuple[int, int]
    corners_px: list[tuple[float, float]]
    robot_size_px: float | None = Field(
        None, gt=0, description="mean box size at the corners, where the robot was put on them"
    )
    leaving_px: list[tuple[float, float]] | None = Field(
        None, description="per inner corner: the robot's point once it faces the next segment"
    )

    @model_validator(mode="after")
    def _check(self) -> ImagePath:
        pts = self.corners_px
        check_image_points("corners_px", pts, self.image_wh, at_least=2)
        if self.leaving_px is not None:
            if len(self.leaving_px) != len(pts) - 2:
                raise ValueError(
                    f"leaving_px has {len(self.leaving_px)} points; the path has "
                    f"{len(pts) - 2} inner corners"
                )
            if self.leaving_px:
                check_image_points("leaving_px", self.leaving_px, self.image_wh, at_least=1)
        for k, seg in enumerate(self.segments):
            if seg.length_px < MIN_SEGMENT_PX:
                raise ValueError(f"segment {k} of the path starts where it ends")
        return self

    @property
    def segments(self) -> list[Segment]:
        starts = [self.corners_px[0], *(self.leaving_px or self.corners_px[1:-1])]
        return [Segment(a, b) for a, b in zip(starts, self.corners_px[1:], strict=True)]


@dataclass(frozen=True)
class Segment:
    """From corner a to corner b, in image pixels (v down)."""

    a_px: tuple[float, float]
    b_px: tuple[float, float]

    @property
    def length_px(self) -> float:
        return math.dist(self.a_px, self.b_px)

    @property
    def heading_rad(self) -> float:
        """The image heading of travel from a to b (DESIGN.md section 2)."""
        return image_heading(*self.a_px, *self.b_px)

    def _unit(self) -> tuple[float, float]:
        du, dv = self.b_px[0] - self.a_px[0], self.b_px[1] - self.a_px[1]
        n = math.hypot(du, dv)
        return du / n, dv / n

    def cross_track_px(self, u: float, v: float) -> float:
        """Signed distance from the segment's line: positive on the left of the direction of
        travel as seen on the screen (the counter-clockwise side), negative on the right."""
        eu, ev = self._unit()
        pu, pv = u - self.a_px[0], v - self.a_px[1]
        # On screen, left of (eu, ev) is (ev, -eu) because v points down.
        return pu * ev - pv * eu

    def along_px(self, u: float, v: float) -> float:
        """How far along the segment the point's projection lies, from a (negative before a)."""
        eu, ev = self._unit()
        return (u - self.a_px[0]) * eu + (v - self.a_px[1]) * ev


def distance_to_path_px(path: ImagePath, u: float, v: float) -> float:
    """Euclidean distance from a point to the nearest point of the path's segments."""
    return min(distance_to_polyline((u, v), [s.a_px, s.b_px]) for s in path.segments)

"""Where the wander has been and which way it drove: the turns aim at what is missing.

Heading labels come from straight driving (camservo.orient.labels), so the wander itself
decides which headings and places the network learns from. A turn that aims at a random
point lets the directions the room favours (its long axis, the way back to the middle)
crowd out the rest: driving toward or away from a far camera is rare, and those are the
headings where the network is weakest. So the wander counts, per 30-degree sector of
its own image heading (the labels' sectors) and per cell of the drawn area, the frames
it drove straight through, and at the fence it turns toward the candidate point inside
that is in the emptiest cell and in the emptiest direction from where it stands.
"""

from __future__ import annotations

import math

import numpy as np

from camservo.angles import image_heading
from camservo.orient.labels import N_SECTORS, sector_of
from camservo.wander.geofence import Geofence

SAMPLES = 96  # points tried per turn; about 60 % of a convex fence's box is inside


class CoverageMemory:
    """Frames of straight driving per image-heading sector and per cell of the fence."""

    def __init__(self, fence: Geofence, cells: int = 4) -> None:
        self.fence, self.cells = fence, cells
        pts = np.asarray(fence.polygon_px, dtype=float)
        self.lo, self.hi = pts.min(axis=0), pts.max(axis=0)
        self.per_sector = np.zeros(N_SECTORS)
        self.per_cell = np.zeros((cells, cells))

    def _cell(self, u: float, v: float) -> tuple[int, int]:
        span = np.maximum(self.hi - self.lo, 1e-9)
        k = np.clip(
            ((np.array([u, v]) - self.lo) / span * self.cells).astype(int), 0, self.cells - 1
        )
        return int(k[0]), int(k[1])

    def add(self, u: float, v: float, heading_rad: float) -> None:
        """One frame of straight driving at (u, v) with this image heading."""
        self.per_sector[int(sector_of(heading_rad))] += 1
        self.per_cell[self._cell(u, v)] += 1

    def target(self, u: float, v: float, margin_px: float, rng: np.random.Generator):
        """The point inside the fence to turn toward, or None where none is far enough off.

        Candidates lie at least margin_px inside and a quarter of the fence's extent from
        (u, v), so that the heading to them is well defined and leads inward.
        """
        reach = 0.25 * float(np.hypot(*(self.hi - self.lo)))
        best, best_score = None, math.inf
        sector_mean = max(1.0, float(self.per_sector.mean()))
        cell_mean = max(1.0, float(self.per_cell.mean()))
        for p in rng.uniform(self.lo, self.hi, size=(SAMPLES, 2)):
            if math.hypot(p[0] - u, p[1] - v) < reach:
                continue
            if self.fence.signed_distance_px(p[0], p[1]) < margin_px:
                continue
            heading = image_heading(u, v, p[0], p[1])
            score = self.per_sector[int(sector_of(heading))] / sector_mean
            score += self.per_cell[self._cell(p[0], p[1])] / cell_mean
            if score < best_score:
                best, best_score = (float(p[0]), float(p[1])), score
        return best

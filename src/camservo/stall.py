"""A box, or a picture, that stands still while the robot drives: stops shared by the
wander and the follow loop.

A detector that has latched on to something else (office_2's chair back, which once led
a wander 2.2 m out of its fence) gives a box every frame, so no blind timeout fires; a
blocked robot does the same. Either way the box does not move while the robot is told
to, and that is the sign: over a window of driving, the box never got farther than
still_box_widths of its own width from where it is now.

The window is measured in whatever says how much the robot was told to move: the wander,
at one constant speed, uses seconds of straight driving; the follow loop, whose speed
varies, metres of commanded travel (a robot told to creep is still told to move).
"""

from __future__ import annotations

import math
import zlib
from collections import deque

import numpy as np


class StillBoxWatch:
    def __init__(self, window: float, still_box_widths: float) -> None:
        self.window, self.still_box_widths = window, still_box_widths
        self.points: deque[tuple[float, float, float]] = deque()  # driven, u_px, v_px

    def reset(self) -> None:
        """Forget the window (the wander after a turn or a stop)."""
        self.points.clear()

    def stands_still(self, driven: float, u_px: float, v_px: float, width_px: float) -> bool:
        """Add this frame's box at `driven` (never decreasing): did it stand still all window?"""
        # Frames with no travel between them (a robot standing or turning on the spot) keep
        # only the latest, so a long stop does not grow the window.
        if self.points and self.points[-1][0] >= driven:
            self.points.pop()
        self.points.append((driven, u_px, v_px))
        # Keep the last point at or before the window's start, so a full window is seen.
        while len(self.points) > 1 and self.points[1][0] <= driven - self.window + 1e-9:
            self.points.popleft()
        moved_px = max(math.hypot(u_px - u, v_px - v) for _, u, v in self.points)
        covered = driven - self.points[0][0]
        return covered >= self.window - 1e-6 and moved_px < self.still_box_widths * width_px


class FrozenPictureWatch:
    """A picture that does not change at all while the robot is told to move.

    A stream stuck upstream (an encoder or a relay repeating its last JPEG) hands out
    one picture again and again with fresh arrival stamps, so no frame timeout fires. A
    real sensor's noise, or the robot's own motion, changes some pixel of every frame;
    so a picture unchanged for timeout_s of commanded motion is a frozen camera. It stays
    frozen until a changed picture comes: standing still, a stuck picture never changes.
    """

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.digest: int | None = None
        self.changed_s = self.moving_since_s = -math.inf
        self.frozen = False

    def update(self, t_s: float, image: np.ndarray, moving: bool) -> bool:
        """This frame's picture at t_s; `moving`: the robot was told to move. Frozen?"""
        # Every other row and column: a stuck stream repeats every byte, and a quarter
        # of the pixels costs ~0.1 ms at 640x480.
        digest = zlib.crc32(np.ascontiguousarray(image[::2, ::2]).data)
        if digest != self.digest:
            self.digest, self.changed_s, self.frozen = digest, t_s, False
        if not moving:
            self.moving_since_s = -math.inf
        elif self.moving_since_s == -math.inf:
            self.moving_since_s = t_s
        if moving and t_s - max(self.changed_s, self.moving_since_s) > self.timeout_s:
            self.frozen = True
        return self.frozen

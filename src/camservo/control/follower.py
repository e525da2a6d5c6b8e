"""The path follower: a PID line follower, a turn on the spot at corners, and the switch.

All of it works on the robot's pose in the image. Cross-track error is measured in robot
sizes: with compensate_projection the size is the robot's apparent size where it is now,
so the same error in metres gives the same correction near and far from the camera
(the paper's conclusion names this non-uniformity as its controller's limit).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from camservo.angles import wrap_pi
from camservo.control.config import FollowerConfig
from camservo.control.path import ImagePath, Segment
from camservo.geometry import box_size_px
from camservo.types import STOP, RobotPose, Twist

Mode = Literal["align", "follow", "done"]


class PathFollower:
    """step(pose) -> Twist. Starts by turning towards the first segment; ends stopped."""

    def __init__(self, path: ImagePath, cfg: FollowerConfig, reference_size_px: float | None):
        """reference_size_px: the one size of the plain controller (for example the mean
        box size at the path's corners); None takes the first size seen."""
        self.path, self.cfg = path, cfg
        self.segments: list[Segment] = path.segments
        self.reference_size_px = reference_size_px
        self.mode: Mode = "align"
        self.k = 0
        self._size_px: float | None = None
        self._last_e: tuple[float, float] | None = None  # (t_s, cross-track in sizes)
        self._integral = 0.0  # of the cross-track error on this segment, sizes x s

    @property
    def segment(self) -> Segment:
        return self.segments[self.k]

    @property
    def done(self) -> bool:
        return self.mode == "done"

    def _scale_px(self, pose: RobotPose) -> float:
        size = box_size_px(pose.box)
        a = self.cfg.size_smoothing
        self._size_px = size if self._size_px is None else (1 - a) * self._size_px + a * size
        if self.reference_size_px is None:
            self.reference_size_px = size
        return self._size_px if self.cfg.compensate_projection else self.reference_size_px

    def errors(self, pose: RobotPose) -> tuple[float, float, float]:
        """(cross-track in robot sizes, heading error in rad, remaining along in sizes)."""
        scale = self._scale_px(pose)
        u, v = pose.u_px, pose.v_px
        seg = self.segment
        e = seg.cross_track_px(u, v) / scale
        remaining = (seg.length_px - seg.along_px(u, v)) / scale
        return e, float(wrap_pi(pose.phi_rad - seg.heading_rad)), remaining

    def step(self, pose: RobotPose) -> Twist:
        if self.mode == "done":
            return STOP
        e, e_phi, remaining = self.errors(pose)
        if self.mode == "align":
            if abs(e_phi) <= self.cfg.aligned_rad:
                self.mode, self._last_e, self._integral = "follow", None, 0.0
            else:
                return self._turn(e_phi)
        if remaining <= self.cfg.corner_reach_sizes:
            if self.k == len(self.segments) - 1:
                self.mode = "done"
                return STOP
            self.k += 1
            self.mode, self._last_e = "align", None
            return self._turn(self.errors(pose)[1])
        return self._follow(pose.t_s, e, e_phi, remaining)

    def _turn(self, e_phi: float) -> Twist:
        c = self.cfg
        omega = float(np.clip(-c.k_turn * e_phi, -c.turn_omega_radps, c.turn_omega_radps))
        if abs(omega) < c.min_turn_omega_radps:
            omega = math.copysign(c.min_turn_omega_radps, omega or -e_phi)
        return Twist(0.0, omega)

    def _follow(self, t_s: float, e: float, e_phi: float, remaining: float) -> Twist:
        c = self.cfg
        de = 0.0
        if self._last_e is not None and t_s > self._last_e[0]:
            dt = t_s - self._last_e[0]
            de = (e - self._last_e[1]) / dt
            self._integral += e * dt
            if c.k_cross_i > 0:
                bound = c.max_i_omega_radps / c.k_cross_i
                self._integral = float(np.clip(self._integral, -bound, bound))
        self._last_e = (t_s, e)
        # Left of the path (e > 0) or pointing left of it (e_phi > 0): turn clockwise.
        omega = -(
            c.k_cross * e + c.k_heading * e_phi + c.k_cross_d * de + c.k_cross_i * self._integral
        )
        speed = c.v_mps * float(np.clip(1.0 - abs(e_phi) / c.slow_heading_rad, 0.0, 1.0))
        # Every corner is a stop to turn on the spot: arrive slowly, so as not to overshoot.
        speed *= float(np.clip(remaining / c.approach_sizes, 0.3, 1.0))
        return Twist(speed, float(np.clip(omega, -c.max_omega_radps, c.max_omega_radps)))

"""DESIGN.md section 8 in the control loop: the reasons to send zero, and the limits.

Each check names its reason, so a stop is never silent. A box off the corridor around
the path stops the robot at once, and latches when it stays off (the robot is somewhere
nobody drew, not a passer-by taken for it for a moment); so does a box that stands still
while the robot drives (camservo.stall: the box is not the robot, or the robot is
blocked); the others clear when the fault does (a fresh frame, the robot seen again, a
confident heading).
"""

from __future__ import annotations

import math

from camservo.control.config import SafetyConfig
from camservo.control.path import ImagePath, distance_to_path_px
from camservo.geometry import box_size_px
from camservo.stall import StillBoxWatch
from camservo.types import STOP, RobotPose, Twist

LINK_DOWN = "robot link down: nothing receives the commands"


def stale_frame(now_s: float, frame_t_s: float | None, timeout_s: float) -> str | None:
    """Why a robot must stand for want of a fresh frame (frame_t_s: the newest's time)."""
    if frame_t_s is None or now_s - frame_t_s > timeout_s:
        return f"stale frame: no frame for more than {timeout_s:g} s"
    return None


class SafetyMonitor:
    def __init__(self, cfg: SafetyConfig, path: ImagePath) -> None:
        self.cfg, self.path = cfg, path
        self.latched: str | None = None
        self.last_seen_s: float | None = None
        self.last_confident_s: float | None = None
        self.off_since_s: float | None = None  # the first of the poses off the corridor now
        self.stops: dict[str, int] = {}
        self.still = StillBoxWatch(cfg.stall_travel_m, cfg.stall_box_widths)
        self.travel_m, self.last_check_s = 0.0, None  # commanded travel, for the stall check

    def check(
        self,
        now_s: float,
        frame_t_s: float | None,
        pose: RobotPose | None,
        driving_v_mps: float = 0.0,
        frozen_picture: bool = False,
        linked: bool = True,
    ) -> str | None:
        """Why the robot must stand still now, or None when it may move.

        driving_v_mps is the speed the robot was last sent, which moved it to this pose;
        frozen_picture: the camera's picture stopped changing while the robot was told to
        move (camservo.stall.FrozenPictureWatch); linked: the robot link has a receiver
        (RobotLink.reachable); cut off, the robot is told nothing and drives no travel.
        """
        driving_v_mps = driving_v_mps if linked else 0.0
        if self.last_check_s is not None:
            self.travel_m += abs(driving_v_mps) * max(0.0, now_s - self.last_check_s)
        self.last_check_s = now_s
        frozen = (
            f"frozen picture: unchanged through {self.cfg.frame_timeout_s:g} s of commanded motion"
            if frozen_picture
            else None
        )
        down = None if linked else LINK_DOWN
        reason = self.latched or down or frozen or self._reason(now_s, frame_t_s, pose)
        if reason is not None:
            key = reason.split(":")[0]
            self.stops[key] = self.stops.get(key, 0) + 1
        return reason

    def usable(self, pose: RobotPose | None) -> bool:
        """Whether the follower may act on this pose (seen, with a confident heading)."""
        return pose is not None and pose.heading_confidence >= self.cfg.min_heading_confidence

    def _reason(self, now_s: float, frame_t_s: float | None, pose: RobotPose | None) -> str | None:
        c = self.cfg
        stale = stale_frame(now_s, frame_t_s, c.frame_timeout_s)
        if stale is not None:
            return stale
        if pose is None:
            if self.last_seen_s is None or now_s - self.last_seen_s > c.lost_timeout_s:
                return f"robot lost: not detected for more than {c.lost_timeout_s:g} s"
            return None  # a short miss: the last command stands
        self.last_seen_s = pose.t_s
        off = distance_to_path_px(self.path, pose.u_px, pose.v_px) / box_size_px(pose.box)
        if off > c.corridor_sizes:
            self.off_since_s = pose.t_s if self.off_since_s is None else self.off_since_s
            if pose.t_s - self.off_since_s >= c.corridor_latch_s:
                self.latched = f"left the corridor: {off:.1f} robot sizes from the path"
                return self.latched
            return f"off the corridor: {off:.1f} robot sizes from the path"
        self.off_since_s = None
        if self.still.stands_still(self.travel_m, pose.u_px, pose.v_px, pose.box.width_px):
            self.latched = (
                f"stalled: the robot's box stood still through {c.stall_travel_m:g} m of "
                "commanded travel"
            )
            return self.latched
        if pose.heading_confidence >= c.min_heading_confidence:
            self.last_confident_s = pose.t_s
            return None
        # One unsure frame is like a short miss; an unsure heading that lasts stops.
        if self.last_confident_s is None or now_s - self.last_confident_s > c.unsure_timeout_s:
            return f"low heading confidence: {pose.heading_confidence:.2f}"
        return None


class CommandLimiter:
    """Speed and acceleration limits on every command; a stop is never slowed down."""

    def __init__(self, cfg: SafetyConfig, max_v_mps: float, max_omega_radps: float) -> None:
        self.cfg, self.max_v, self.max_omega = cfg, max_v_mps, max_omega_radps
        self.last = STOP
        self.last_t_s: float | None = None

    def limit(self, t_s: float, twist: Twist) -> Twist:
        twist = twist.clipped(self.max_v, self.max_omega)
        if twist.is_zero:
            out = STOP
        else:
            dt = 0.0 if self.last_t_s is None else max(0.0, t_s - self.last_t_s)
            out = Twist(
                _towards(self.last.v_mps, twist.v_mps, self.cfg.max_accel_mps2 * dt),
                _towards(self.last.omega_radps, twist.omega_radps, self.cfg.max_alpha_radps2 * dt),
            )
        self.last, self.last_t_s = out, t_s
        return out


def _towards(current: float, target: float, step: float) -> float:
    if math.isclose(current, target) or abs(target - current) <= step:
        return target
    return current + math.copysign(step, target - current)


def standstill(reason: str, stopped_s: float, cfg: SafetyConfig) -> Twist:
    """Zero, except a slow turn on the spot once a stop for an unclear heading has lasted."""
    unsure = reason.startswith("low heading confidence")
    if unsure and cfg.unsure_turn_omega_radps > 0 and stopped_s >= cfg.unsure_turn_after_s:
        return Twist(0.0, cfg.unsure_turn_omega_radps)
    return STOP

"""What one robot of a fleet does while it is known: follow its path, or wander in its
geofence. The fleet loop (camservo.fleet.run) asks each robot's task why it must stand,
and what to send when it may move; a hold (a probe of another robot, giving way) is
told to the task, so that what it saw before the hold does not count afterwards."""

from __future__ import annotations

import math
from typing import Protocol

from camservo.angles import angle_diff, image_heading
from camservo.control.config import SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.safety import LINK_DOWN, SafetyMonitor, stale_frame
from camservo.fleet.separation import apart_sizes
from camservo.types import RobotPose, Twist
from camservo.wander.controller import WanderController


class Task(Protocol):
    # Whether, giving way, it only ever moves away from the other robot: two such robots
    # may come nearer (camservo.fleet.config.SeparationConfig's wander_ distances).
    moves_away: bool

    @property
    def done(self) -> bool: ...

    @property
    def latched(self) -> str | None:
        """A fault that does not clear: the run ends."""

    def limits(self) -> tuple[float, float]:
        """The fastest it drives and turns, m/s and rad/s."""

    def check(
        self,
        now_s: float,
        frame_t_s: float | None,
        pose: RobotPose | None,
        v_mps: float,
        linked: bool,
    ) -> str | None:
        """Why the robot must stand now (None: it may move). v_mps: what it was last sent."""

    def step(self, now_s: float, pose: RobotPose | None, others: list[RobotPose]) -> Twist | None:
        """The command (None: the last one stands). others: the other robots known now."""

    def give_way(self, now_s: float, pose: RobotPose, to: RobotPose) -> Twist | None:
        """What it does instead of standing for `to` (None: it stands, or backs away, as
        camservo.fleet.separation says). Only a motion that takes it no nearer to `to`."""

    def held(self, now_s: float) -> None:
        """The robot was held still (or moved by someone else) up to now."""


class FollowTask:
    """Along its own path: the one-robot loop's follower and safety monitor."""

    moves_away = False

    def __init__(self, follower: PathFollower, safety_cfg: SafetyConfig) -> None:
        self.follower = follower
        self.safety = SafetyMonitor(safety_cfg, follower.path)

    @property
    def done(self) -> bool:
        return self.follower.done

    @property
    def latched(self) -> str | None:
        return self.safety.latched

    def limits(self) -> tuple[float, float]:
        f = self.follower.cfg
        return f.v_mps, max(f.max_omega_radps, f.turn_omega_radps)

    def check(self, now_s, frame_t_s, pose, v_mps, linked):
        return self.safety.check(now_s, frame_t_s, pose, v_mps, False, linked)

    def step(self, now_s, pose, others):
        return self.follower.step(pose) if self.safety.usable(pose) else None

    def give_way(self, now_s, pose, to):
        return None  # its path may lead through the other: it stands

    def held(self, now_s: float) -> None:
        pass  # the follower works on each pose alone


class WanderTask:
    """Wandering in its geofence for duration_s (camservo.wander.controller), turning away
    from the robots it drives toward within keep_sizes, as it turns at the fence; where
    separation asks it to stand for a robot, it turns away from it and drives off
    instead (away, never nearer), and stands only while it cannot tell its heading.

    Its heading is the one from its recent straight motion, as the wander's alone, or
    right after a turn or a hold the heading network's where it is sure
    (safety.min_heading_confidence). A robot it cannot see it stops itself
    (blind_timeout_s); it stands, besides, on a stale frame or a link down."""

    moves_away = True

    def __init__(
        self,
        controller: WanderController,
        duration_s: float,
        safety_cfg: SafetyConfig,
        keep_sizes: float,
    ) -> None:
        self.controller, self.duration_s = controller, duration_s
        self.safety_cfg, self.keep_sizes = safety_cfg, keep_sizes
        self.started_s: float | None = None
        self.now_s = 0.0
        self.avoid_turns = 0

    @property
    def done(self) -> bool:
        return self.started_s is not None and self.now_s - self.started_s >= self.duration_s

    @property
    def latched(self) -> str | None:
        return None

    def limits(self) -> tuple[float, float]:
        c = self.controller
        return c.cfg.v_mps, abs(c.rotation.commanded_omega_radps)

    def check(self, now_s, frame_t_s, pose, v_mps, linked):
        self.now_s = now_s
        self.started_s = now_s if self.started_s is None else self.started_s
        if not linked:
            return LINK_DOWN
        return stale_frame(now_s, frame_t_s, self.safety_cfg.frame_timeout_s)

    def step(self, now_s, pose, others):
        if pose is not None and self.controller.mode in ("straight", "returning"):
            # Turns away from robots leave it little straight motion to see itself
            # leave the fence by: outside, the sure heading network turns it back.
            heading = self._heading(pose)
            if heading is not None and self.controller.leaving(pose.box, heading):
                return self.controller.come_back(now_s, pose.box, heading)
            near = [o for o in others if apart_sizes(pose.box, o.box) < self.keep_sizes]
            turn = self._away_from(now_s, pose, near)
            if turn is not None:
                return turn
        return self.controller.step(now_s, pose.box if pose is not None else None)

    def give_way(self, now_s, pose, to):
        if self.controller.mode == "turn":
            return self.controller.step(now_s, pose.box)  # on the spot
        if self._heading(pose) is None:
            return None
        turn = self._away_from(now_s, pose, [to])
        return turn if turn is not None else self.controller.step(now_s, pose.box)

    def _away_from(self, now_s: float, pose: RobotPose, near: list[RobotPose]) -> Twist | None:
        """A turn away from the robots near it, where it drives toward one of them."""
        heading = self._heading(pose)
        if heading is None or not near:
            return None
        u, v = pose.box.centre_px
        toward = [
            abs(float(angle_diff(image_heading(u, v, *o.box.centre_px), heading))) < math.pi / 2
            for o in near
        ]
        if not any(toward):
            return None
        self.avoid_turns += 1
        return self.controller.turn_away(now_s, pose.box, [o.box for o in near], heading)

    def _heading(self, pose: RobotPose) -> float | None:
        heading = self.controller.heading_from_motion()
        if heading is None and pose.heading_confidence >= self.safety_cfg.min_heading_confidence:
            heading = pose.phi_rad
        return heading

    def held(self, now_s: float) -> None:
        self.controller.restart(now_s)

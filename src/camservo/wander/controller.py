"""The wander controller: straight ahead, a random open-loop turn at the fence, repeat.

It sees only the detector's box and the clock, and turns with the rotation model from
the spins (seconds per radian at the commanded rate). It reads its heading only from its
own recent straight motion (the box-to-box vector, as the labels do): at the fence the
random turn aims at a random heading toward the inside when that motion is known, and is
uniform otherwise; with steer_to_coverage the aim is the point inside whose direction and
place it has driven least (camservo.wander.coverage), and once it drives and sees its new
heading more than aim_tolerance_deg off that aim, it turns again (at most aim_retries
times), by the difference scaled with what its last turn did in the picture (a secant
step): perspective makes an open-loop turn by an image angle miss most in the depth
direction. When the box is outside and still moving out, it turns toward the polygon's
centre and drives back in. With no detection for blind_timeout_s it stops until the
robot is seen again.

A box that does not move while the robot drives is not a trustworthy robot
(camservo.stall): after stall_s of driving with the box moved less than stall_box_widths,
it stops and stays stopped until the box shows up
somewhere else (half a box width away or more), that is, until the robot is found again.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from camservo.angles import angle_diff, image_heading
from camservo.config import Seed
from camservo.spin.schema import RotationCalibration
from camservo.stall import StillBoxWatch
from camservo.types import STOP, Box, Twist
from camservo.wander.coverage import SAMPLES, CoverageMemory
from camservo.wander.geofence import Geofence


class WanderConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    minutes: float = Field(45.0, gt=0, le=600, description="how long the step wanders at most")
    # Off by default: in the demo's lockstep simulator the trainer fell behind the wander
    # and ended it at its 3-minute minimum, on half the labels (docs/deployment.md).
    learn_heading: bool = Field(
        False,
        description="train the heading network in the background and end the wander once "
        "its validation error stops improving (orient_live)",
    )
    v_mps: float = Field(0.25, gt=0, le=1.5)
    min_turn_deg: float = Field(90.0, ge=0, le=360)
    max_turn_deg: float = Field(270.0, ge=0, le=360)
    steer_to_coverage: bool = Field(
        True,
        description="at the fence, turn toward the headings and places driven least so far "
        "(else a random heading toward the inside)",
    )
    blind_timeout_s: float = Field(0.5, gt=0, le=5)
    boundary_margin: float = Field(
        0.5,
        ge=0,
        le=3,
        description="turn when the box's ground point is this many box widths from the edge",
    )
    grace_s: float = Field(
        2.0, ge=0, le=60, description="after a turn, drive this long before the next"
    )
    motion_window_s: float = Field(
        1.0, gt=0, description="recent straight motion that gives heading"
    )
    # In box sizes as the labels' threshold is (camservo.orient.labels): a far robot driving
    # away from the camera moves its box a few pixels a second.
    min_motion_box: float = Field(
        0.15, ge=0, le=10, description="recent motion under this many box sizes: heading unknown"
    )
    min_motion_px: float = Field(2.0, gt=0)
    # An open-loop turn by an image angle misses in the depth direction, where perspective
    # squeezes a wide fan of image headings into a few degrees on the floor.
    aim_tolerance_deg: float = Field(
        20.0, gt=0, le=180, description="after a steered turn, a heading this far off: turn again"
    )
    aim_retries: int = Field(3, ge=0, le=10, description="corrective turns after a steered turn")
    # Over 1.6 s of straight driving (0.4 m at 0.25 m/s, the follow loop's stall travel) the
    # box moved 0.13 widths or more in every window that was on the robot; 2 s, the first
    # setting, missed a passer-by taken for the robot in the workshop, where the fence
    # turned the robot after 1.8 s (benchmarks/wander_stall.py on the 45-minute wanders).
    stall_s: float = Field(1.6, gt=0, le=30, description="driving this long with a still box")
    stall_box_widths: float = Field(
        0.05, ge=0, le=1, description="a box that moved less than this many widths is still"
    )
    seed: Seed = 0


# The image-to-floor ratio of turn angles a corrective turn trusts; outside it the last
# turn's change was lost in noise.
MIN_GAIN, MAX_GAIN = 0.2, 5.0
AWAY_RAD = math.radians(120.0)  # turn_away's least angle from the other robot


@dataclass
class _Aim:
    heading_rad: float  # the image heading aimed at
    before_rad: float  # the image heading before the last turn
    turn_rad: float  # that turn, as commanded
    retries: int = 0


@dataclass
class _Turn:
    until_s: float
    omega_radps: float
    then: str


class WanderController:
    def __init__(self, fence: Geofence, rotation: RotationCalibration, cfg: WanderConfig) -> None:
        self.fence, self.rotation, self.cfg = fence, rotation, cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.mode = "straight"
        self.turn: _Turn | None = None
        self.aim: _Aim | None = None  # the image heading a steered turn aimed at
        self.last_seen_s: float | None = None
        self.straight_since_s = 0.0
        self.track: deque[tuple[float, float, float, float]] = deque()  # t, u, v, distance
        self.blind_stops = self.stall_stops = 0
        self.stalled_at_px: tuple[float, float] | None = None
        self.still = StillBoxWatch(cfg.stall_s, cfg.stall_box_widths)
        self.box_size_px = 0.0
        self.coverage = CoverageMemory(fence)

    # A turn by angle_rad at the commanded rate lasts angle * seconds-per-radian.
    def _start_turn(self, t_s: float, angle_rad: float, then: str) -> Twist:
        omega = math.copysign(self.rotation.commanded_omega_radps, angle_rad)
        self.turn = _Turn(t_s + abs(angle_rad) * self.rotation.s_per_rad, omega, then)
        self.mode = "turn"
        self.track.clear()
        self.still.reset()
        return Twist(0.0, omega)

    def _go_straight(self, t_s: float, mode: str = "straight") -> Twist:
        self.mode, self.straight_since_s = mode, t_s
        self.still.reset()
        return Twist(self.cfg.v_mps, 0.0)

    def heading_from_motion(self) -> float | None:
        """The image heading of its recent straight motion, where it moved enough to tell."""
        return self._motion()[0]

    def restart(self, t_s: float) -> None:
        """Go on after the robot was held still or moved by someone else: what it saw
        before is stale. A stall stays (only a box somewhere else ends it); at the fence
        it may turn at once."""
        if self.mode != "stalled":
            self.mode, self.turn, self.aim = "straight", None, None
        self.straight_since_s = t_s - self.cfg.grace_s
        self.track.clear()
        self.still.reset()

    def turn_away(self, t_s: float, box: Box, others: list[Box], heading_rad: float) -> Twist:
        """Turn on the spot from heading_rad away from the others (robots near it), to a
        point inside the fence in a direction at least 120 degrees from every one of
        theirs where there is one (else the farthest from them), then go on."""
        u, v = box.bottom_centre_px
        toward = [image_heading(u, v, *o.bottom_centre_px) for o in others]
        margin_px = self.cfg.boundary_margin * box.width_px
        polygon = np.asarray(self.fence.polygon_px, dtype=float)
        best, best_off, away = toward[0] + math.pi, 0.0, []
        for pu, pv in self.rng.uniform(polygon.min(axis=0), polygon.max(axis=0), (SAMPLES, 2)):
            if self.fence.signed_distance_px(pu, pv) < margin_px:
                continue
            direction = image_heading(u, v, pu, pv)
            off = min(abs(float(angle_diff(direction, t))) for t in toward)
            away += [direction] if off >= AWAY_RAD else []
            best, best_off = (direction, off) if off > best_off else (best, best_off)
        target = away[int(self.rng.integers(len(away)))] if away else best
        self.aim = None
        return self._start_turn(t_s, float(angle_diff(target, heading_rad)), "straight")

    def leaving(self, box: Box, heading_rad: float) -> bool:
        """Whether the box's ground point is outside the fence, heading away from its middle."""
        u, v = box.bottom_centre_px
        if self.fence.signed_distance_px(u, v) >= 0:
            return False
        home = image_heading(u, v, *self.fence.centroid_px)
        return abs(float(angle_diff(home, heading_rad))) > math.pi / 2

    def come_back(self, t_s: float, box: Box, heading_rad: float) -> Twist:
        """Turn toward the fence's middle from heading_rad, then drive back in."""
        u, v = box.bottom_centre_px
        return self._come_back(t_s, u, v, heading_rad)

    def _motion(self) -> tuple[float | None, bool]:
        """(image heading from recent straight motion, whether it leads out of the fence)."""
        if len(self.track) < 2:
            return None, False
        _, u1, v1, d1 = self.track[0]
        _, u2, v2, d2 = self.track[-1]
        need_px = max(self.cfg.min_motion_px, self.cfg.min_motion_box * self.box_size_px)
        if math.hypot(u2 - u1, v2 - v1) < need_px:
            return None, False
        return image_heading(u1, v1, u2, v2), d2 < d1

    def step(self, t_s: float, box: Box | None) -> Twist:
        """The command for this frame's detection (None: the robot was not found)."""
        if box is None:
            if self.mode == "stalled":
                return STOP  # only a box somewhere else ends a stall
            if self.last_seen_s is None or t_s - self.last_seen_s >= self.cfg.blind_timeout_s:
                if self.mode != "blind":
                    self.blind_stops += 1
                self.mode, self.turn, self.aim = "blind", None, None
                return STOP
            # A short miss: carry on with what it was doing.
            return self._turning(t_s) if self.mode == "turn" else Twist(self.cfg.v_mps, 0.0)
        self.last_seen_s = t_s
        if self.mode == "blind":
            self.track.clear()
            return self._go_straight(t_s)
        if self.mode == "turn":
            return self._turning(t_s)
        u, v = box.bottom_centre_px
        self.box_size_px = math.sqrt(box.area_px2)
        if self.mode == "stalled":
            return self._stalled(t_s, u, v, box)
        if self.still.stands_still(t_s, u, v, box.width_px):
            self.stall_stops += 1
            self.mode, self.stalled_at_px, self.aim = "stalled", (u, v), None
            return STOP
        distance = self.fence.signed_distance_px(u, v)
        margin = self.cfg.boundary_margin * box.width_px
        self.track.append((t_s, u, v, distance))
        while self.track and self.track[0][0] < t_s - self.cfg.motion_window_s:
            self.track.popleft()
        heading, moving_out = self._motion()
        if heading is not None:
            self.coverage.add(u, v, heading)
        driven_s = t_s - self.straight_since_s
        if distance < 0 and moving_out and driven_s >= self.cfg.motion_window_s:
            return self._come_back(t_s, u, v, heading)
        if self.mode == "returning":
            return self._go_straight(t_s) if distance > margin else Twist(self.cfg.v_mps, 0.0)
        if distance < margin and driven_s >= self.cfg.grace_s:
            return self._start_turn(t_s, self._random_turn(u, v, heading, margin), "straight")
        if heading is not None and driven_s >= self.cfg.motion_window_s and distance > margin:
            correction = self._correction(heading)
            if correction is not None:
                return self._start_turn(t_s, correction, "straight")
        return Twist(self.cfg.v_mps, 0.0)

    def _correction(self, heading: float) -> float | None:
        """The turn that brings a steered heading that missed back to its aim, if any."""
        if self.aim is None or self.mode != "straight":
            return None
        error = float(angle_diff(self.aim.heading_rad, heading))
        on_aim = abs(error) <= math.radians(self.cfg.aim_tolerance_deg)
        if on_aim or self.aim.retries >= self.cfg.aim_retries:
            self.aim = None
            return None
        # The secant step: the last turn changed the image heading by `seen` for turn_rad
        # on the floor, and the next goes by that ratio (image angles stretch in the
        # depth direction and squeeze across it). A turn that did not show tells
        # nothing: then as commanded.
        last = self.aim.turn_rad
        seen = last + float(angle_diff(heading, self.aim.before_rad + last))  # unwrapped
        gain = seen / last if abs(last) > 0.05 else 1.0
        if not MIN_GAIN <= gain <= MAX_GAIN:
            gain = 1.0
        turn = float(np.clip(error / gain, -math.pi, math.pi))
        self.aim.before_rad, self.aim.turn_rad = heading, turn
        self.aim.retries += 1
        return turn

    def _stalled(self, t_s: float, u: float, v: float, box: Box) -> Twist:
        assert self.stalled_at_px is not None
        su, sv = self.stalled_at_px
        if math.hypot(u - su, v - sv) < 0.5 * box.width_px:
            return STOP
        self.stalled_at_px = None
        self.track.clear()
        return self._go_straight(t_s)

    def _random_turn(self, u: float, v: float, heading: float | None, margin_px: float) -> float:
        """A random turn; with the heading known from motion, one that points back inside,
        toward what the wander has driven least where steer_to_coverage is on."""
        if heading is None:
            lo, hi = math.radians(self.cfg.min_turn_deg), math.radians(self.cfg.max_turn_deg)
            return float(self.rng.uniform(lo, hi)) * (1 if self.rng.random() < 0.5 else -1)
        point = None
        if self.cfg.steer_to_coverage:
            point = self.coverage.target(u, v, margin_px, self.rng)
        if point is None:
            cu, cv = self.fence.centroid_px
            target = image_heading(u, v, cu, cv) + float(self.rng.uniform(-1.0, 1.0))
            return float(angle_diff(target, heading))
        target = image_heading(u, v, *point)
        turn = float(angle_diff(target, heading))
        self.aim = _Aim(target, heading, turn)
        return turn

    def _turning(self, t_s: float) -> Twist:
        assert self.turn is not None
        if t_s < self.turn.until_s:
            return Twist(0.0, self.turn.omega_radps)
        then = self.turn.then
        self.turn = None
        return self._go_straight(t_s, then)

    def _come_back(self, t_s: float, u: float, v: float, heading: float | None) -> Twist:
        self.aim = None
        cu, cv = self.fence.centroid_px
        home = image_heading(u, v, cu, cv)
        angle = math.pi if heading is None else float(angle_diff(home, heading))
        return self._start_turn(t_s, angle, "returning")

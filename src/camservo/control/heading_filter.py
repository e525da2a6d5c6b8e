"""A light filter on the image heading: the network, the commands, and the robot's own track.

The orientation network is accurate on average but not everywhere: on office_1's segment
away from the camera it read 8 to 17 degrees low for seconds at a time, and in the
workshop's far field its confidence drops below the stop threshold. Two other sources
know the heading:

- the commanded turn rate, which predicts how phi changes between frames (open loop, so
  its uncertainty grows with time and with the turn);
- the robot's track in the picture while it drives forward: the direction from where its
  point was a moment ago to where it is now is the image heading (the paper's labelling
  principle, applied online), corrected by half the angle turned in between.

A Kalman filter on (phi, b) fuses them, with innovations wrapped to (-pi, pi]: the
network reads phi + b, where b is its bias in this part of the picture and for this
heading, a slow random walk; the track reads phi itself, and so calibrates b while the
robot drives, so that between track readings and on the corners' turns the network
still counts, at its own rate, without its bias. A network reading far from a confident
estimate is taken for a front/back flip and dropped. The
pose leaves the filter with the filtered heading and a confidence of its own: 1 while
the filter's standard deviation is within `sigma_ok_deg`, falling to 0 at twice that.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from camservo.angles import image_heading, wrap_2pi, wrap_pi
from camservo.geometry import box_size_px
from camservo.types import RobotPose, Twist


class HeadingFilterConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    # Off by default: on office_1's trials it made the far segment swing by 8 cm where the
    # network alone gave 3 (README, "Trial figures"); kept, measured, for cameras where
    # the network's doubt is the limit.
    enabled: bool = False
    network_sigma_deg: float = Field(
        4.0, gt=0, description="one confident network reading, its bias apart"
    )
    min_network_confidence: float = Field(0.5, ge=0, le=1, description="below: not used")
    flip_gate_deg: float = Field(
        60.0, gt=0, le=180, description="a reading this far from a sure estimate is a flip"
    )
    drift_deg_per_sqrt_s: float = Field(3.0, ge=0, description="growth of doubt, standing")
    bias_sigma_deg: float = Field(10.0, ge=0, description="the network's bias, before any track")
    max_bias_deg: float = Field(
        25.0, gt=0, description="a larger disagreement is the network's error, not its bias"
    )
    bias_drift_deg_per_sqrt_s: float = Field(
        3.0, ge=0, description="how fast the network's bias changes as the robot moves on"
    )
    # The bias depends on the heading as much as on the place: a turn makes it new.
    bias_deg_per_turn_rad: float = Field(
        6.0, ge=0, description="doubt about the bias added per radian turned"
    )
    turn_rate_error: float = Field(
        0.2, ge=0, le=1, description="share of a commanded turn the prediction may miss"
    )
    track_window_s: float = Field(0.8, gt=0, description="span of one track reading")
    track_min_sizes: float = Field(
        0.15, gt=0, description="a track reading needs this much travel, in robot sizes"
    )
    track_max_turn_radps: float = Field(0.4, gt=0, description="only nearly straight driving")
    track_jitter_px: float = Field(
        0.5, gt=0, description="noise of the robot's point (measured: within 0.5 px)"
    )
    sigma_ok_deg: float = Field(15.0, gt=0, description="confidence 1 up to this doubt")


NETWORK_READS = np.array([1.0, 1.0])  # phi + bias
TRACK_READS = np.array([1.0, 0.0])  # phi


@dataclasses.dataclass
class _Seen:
    t_s: float
    u_px: float
    v_px: float
    command: Twist  # sent after this frame


class HeadingFilter:
    def __init__(self, cfg: HeadingFilterConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """A new run: nothing known."""
        self.x: np.ndarray | None = None  # (phi_rad, network bias_rad)
        self.p = np.zeros((2, 2))
        self.t_s: float | None = None
        self.command = Twist()
        self.track: deque[_Seen] = deque()
        self.last_track_update_s = -math.inf
        self.flips_dropped = self.track_updates = 0

    @property
    def phi_rad(self) -> float | None:
        return None if self.x is None else float(wrap_2pi(self.x[0]))

    @property
    def sigma_deg(self) -> float:
        return math.inf if self.x is None else math.degrees(math.sqrt(self.p[0, 0]))

    def commanded(self, twist: Twist) -> None:
        """The command just sent: it drives the prediction until the next frame."""
        self.command = twist
        if self.track:
            self.track[-1].command = twist

    def _predict(self, t_s: float) -> None:
        if self.t_s is not None and self.x is not None:
            c = self.cfg
            dt = max(0.0, t_s - self.t_s)
            turned = self.command.omega_radps * dt
            self.x[0] += turned
            self.p[0, 0] += (
                math.radians(c.drift_deg_per_sqrt_s) ** 2 * dt + (c.turn_rate_error * turned) ** 2
            )
            self.p[1, 1] += (
                math.radians(c.bias_drift_deg_per_sqrt_s) ** 2 * dt
                + (math.radians(c.bias_deg_per_turn_rad) * turned) ** 2
            )
        self.t_s = t_s

    def _update(self, h: np.ndarray, measured_rad: float, var_rad2: float) -> None:
        assert self.x is not None
        innovation = float(wrap_pi(measured_rad - h @ self.x))
        s = float(h @ self.p @ h) + var_rad2
        gain = self.p @ h / s
        self.x = self.x + gain * innovation
        self.p = self.p - np.outer(gain, h @ self.p)
        limit = math.radians(self.cfg.max_bias_deg)
        self.x[1] = float(np.clip(self.x[1], -limit, limit))

    def _start(self, phi_rad: float, var_rad2: float) -> None:
        self.x = np.array([phi_rad, 0.0])
        self.p = np.diag([var_rad2, math.radians(self.cfg.bias_sigma_deg) ** 2])

    def _network(self, pose: RobotPose) -> None:
        c = self.cfg
        if pose.heading_confidence < c.min_network_confidence:
            return
        var = math.radians(c.network_sigma_deg) ** 2
        if self.x is None:
            self._start(pose.phi_rad, var + math.radians(c.bias_sigma_deg) ** 2)
            return
        gap = abs(float(wrap_pi(pose.phi_rad - self.x.sum())))
        if gap > math.radians(c.flip_gate_deg) and self.sigma_deg < c.flip_gate_deg / 3:
            self.flips_dropped += 1
            return
        self._update(NETWORK_READS, pose.phi_rad, var)

    def _track(self, pose: RobotPose) -> None:
        c = self.cfg
        while self.track and self.track[0].t_s < pose.t_s - c.track_window_s:
            self.track.popleft()
        if not self.track or self.track[0].t_s <= self.last_track_update_s:
            return
        first = self.track[0]
        window = list(self.track)
        if not all(
            s.command.v_mps > 0 and abs(s.command.omega_radps) <= c.track_max_turn_radps
            for s in window
        ):
            return
        moved_px = math.dist((first.u_px, first.v_px), (pose.u_px, pose.v_px))
        if moved_px < c.track_min_sizes * box_size_px(pose.box):
            return
        # The chord of an arc points along the heading at its middle: add the half turn.
        ends_s = [s.t_s for s in window[1:]] + [pose.t_s]
        turned = sum(
            s.command.omega_radps * (t1 - s.t_s) for s, t1 in zip(window, ends_s, strict=True)
        )
        chord = image_heading(first.u_px, first.v_px, pose.u_px, pose.v_px)
        var = (2 * c.track_jitter_px / moved_px) ** 2 + (c.turn_rate_error * turned / 2) ** 2
        measured = chord + turned / 2
        if self.x is None or abs(float(wrap_pi(measured - self.x[0]))) > math.radians(
            c.flip_gate_deg
        ):
            self._start(measured, var)  # nothing yet, or a flip: driving forward says so
        else:
            self._update(TRACK_READS, measured, var)
        self.last_track_update_s = pose.t_s
        self.track_updates += 1

    def observe(self, pose: RobotPose | None, t_s: float) -> RobotPose | None:
        """The pose with the filtered heading and the filter's confidence; None stays None."""
        if not self.cfg.enabled:
            return pose
        self._predict(t_s)
        if pose is None:
            self.track.clear()  # a gap in the track is no straight line
            return None
        self._network(pose)
        self._track(pose)
        self.track.append(_Seen(pose.t_s, pose.u_px, pose.v_px, self.command))
        if self.phi_rad is None:
            return pose
        ok = self.cfg.sigma_ok_deg
        confidence = min(1.0, max(0.0, 2.0 - self.sigma_deg / ok))
        return dataclasses.replace(pose, phi_rad=self.phi_rad, heading_confidence=confidence)

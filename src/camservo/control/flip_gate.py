"""A gate between the heading network and the controller: no sudden flip is acted on.

A robot cannot turn faster than it is told to. So a confident network heading far from
the last accepted one, carried forward by the commanded turn rate, is not a turn: it is
the network seeing the robot wrongly (half hidden by a passer-by, front and back alike
at a distance). Such a heading leaves the gate with confidence 0, so the loop holds the
last command for a moment and then stops, as for any unsure heading; the heading itself
is passed on unchanged, for recorders and the page. A disagreement the network keeps up,
consistently, for `confirm_s` is believed: the gate then starts again from it (a robot
that was carried, or a first heading that was the flip); a frame without the robot or
without a confident heading breaks that. A robot turns only when told to, so the
expected heading holds while it stands, lost or unsure; only after `stale_s` without an
accepted heading does the gate start again from the next confident one.

Unlike the heading filter (camservo.control.heading_filter), it never changes a heading
it lets through: where the network is right, the controller sees exactly what it says.
"""

from __future__ import annotations

import dataclasses
import math

from pydantic import Field

from camservo.angles import wrap_pi
from camservo.config import ConfigModel
from camservo.types import RobotPose, Twist


class FlipGateConfig(ConfigModel):
    enabled: bool = True
    gate_deg: float = Field(
        60.0, gt=0, le=180, description="a confident heading this far from the expected one is held"
    )
    # The commanded turn is a prediction: the robot may turn less or more (lag, slip).
    turn_rate_error: float = Field(
        0.3, ge=0, le=1, description="share of a commanded turn the prediction may miss"
    )
    confirm_s: float = Field(
        1.5, gt=0, le=10, description="a disagreement kept up this long, consistently, is believed"
    )
    stale_s: float = Field(
        10.0, gt=0, le=600, description="no accepted heading for this long: start again"
    )


@dataclasses.dataclass
class _Track:
    phi_rad: float  # carried forward by the commanded turn
    t_s: float  # of the last heading that kept it
    turned_rad: float = 0.0  # commanded turn since then, for the slack


class FlipGate:
    """min_confidence: the controller's (safety.min_heading_confidence); a heading below
    it is acted on by nobody, and passes untouched."""

    def __init__(self, cfg: FlipGateConfig, min_confidence: float) -> None:
        self.cfg, self.min_confidence = cfg, min_confidence
        self.reset()

    def reset(self) -> None:
        self.accepted: _Track | None = None
        self.pending: _Track | None = None  # a disagreement, and since when
        self.pending_since_s = 0.0
        self.command = Twist()
        self.last_t_s: float | None = None
        self.held = 0

    def commanded(self, twist: Twist) -> None:
        """The command just sent: it turns the expected heading until the next frame."""
        self.command = twist

    def _carry(self, t_s: float) -> None:
        dt = 0.0 if self.last_t_s is None else max(0.0, t_s - self.last_t_s)
        turned = self.command.omega_radps * dt
        for track in (self.accepted, self.pending):
            if track is not None:
                track.phi_rad += turned
                track.turned_rad += abs(turned)
        self.last_t_s = t_s

    def _agrees(self, track: _Track, phi_rad: float) -> bool:
        slack = math.radians(self.cfg.gate_deg) + self.cfg.turn_rate_error * track.turned_rad
        return abs(float(wrap_pi(phi_rad - track.phi_rad))) <= slack

    def observe(self, pose: RobotPose | None, t_s: float) -> RobotPose | None:
        """The pose, its confidence set to 0 where its heading is a sudden flip."""
        if not self.cfg.enabled:
            return pose
        self._carry(t_s)
        if pose is None or pose.heading_confidence < self.min_confidence:
            self.pending = None  # a gap: what was kept up is not consistent any more
            return pose
        a = self.accepted
        if a is None or t_s - a.t_s > self.cfg.stale_s or self._agrees(a, pose.phi_rad):
            self.accepted, self.pending = _Track(pose.phi_rad, t_s), None
            return pose
        if self.pending is None or not self._agrees(self.pending, pose.phi_rad):
            self.pending, self.pending_since_s = _Track(pose.phi_rad, t_s), t_s
        elif t_s - self.pending_since_s >= self.cfg.confirm_s:
            self.accepted, self.pending = _Track(pose.phi_rad, t_s), None
            return pose
        else:
            self.pending.phi_rad, self.pending.t_s = pose.phi_rad, t_s
            self.pending.turned_rad = 0.0
        self.held += 1
        return dataclasses.replace(pose, heading_confidence=0.0)

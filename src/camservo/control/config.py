"""Gains, limits and safety bounds of path following (one block of the deployment YAML)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from camservo.control.heading_filter import HeadingFilterConfig


class FollowerConfig(BaseModel):
    """The line follower, the corner turn and the switching between them.

    Distances are in robot sizes: a pixel is more metres far from the camera than near
    it, and the robot's apparent size measures that locally (the projective compensation).
    With compensate_projection off, one fixed size is used everywhere: the paper's plain
    image-space controller.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    v_mps: float = Field(0.2, gt=0, le=1.5, description="cruise speed on a segment")
    # A cross-track error in the camera's depth direction looks up to about 3 times
    # smaller in the picture than one across it (the robot's size does not show that
    # foreshortening), so the gain is sized for the foreshortened case: on office_1's far
    # segment k_cross 2.0 left a slow, lightly damped swing of 11 cm.
    k_cross: float = Field(4.0, ge=0, description="rad/s per robot size of cross-track error")
    k_heading: float = Field(1.5, ge=0, description="rad/s per rad of heading error")
    k_cross_d: float = Field(0.3, ge=0, description="rad/s per robot size/s (the D term)")
    # A PD law holds the robot off the line by k_heading / k_cross times any bias of the
    # heading estimate (measured: 8 to 10 degrees on office_1's segment away from the
    # camera, 8 cm on the floor). The integral term removes that steady offset; with
    # these gains the linearised loop's slowest pole is about 3 s at 0.2 m/s (README).
    k_cross_i: float = Field(
        1.0, ge=0, description="rad/s per robot size x second of cross-track error (I term)"
    )
    max_i_omega_radps: float = Field(
        0.4, ge=0, description="the I term's share of omega is clamped here (anti-windup)"
    )
    slow_heading_rad: float = Field(
        math.radians(45), gt=0, description="speed falls to zero at this heading error"
    )
    max_omega_radps: float = Field(1.2, gt=0, le=6)
    turn_omega_radps: float = Field(0.8, gt=0, le=6, description="top rate of the corner turn")
    k_turn: float = Field(2.0, gt=0, description="corner turn: rad/s per rad still to go")
    min_turn_omega_radps: float = Field(0.15, ge=0, description="so small turns still finish")
    aligned_rad: float = Field(math.radians(2), gt=0, description="turn done within this")
    corner_reach_sizes: float = Field(
        0.0, ge=0, description="switch to the turn this many sizes before the corner"
    )
    approach_sizes: float = Field(
        1.0, gt=0, description="slow down over the last this many sizes before each corner"
    )
    compensate_projection: bool = True
    size_smoothing: float = Field(0.2, gt=0, le=1, description="EMA weight of a new box size")
    point: Literal["centre", "bottom_centre"] = Field(
        "centre", description="the point of the box that stands for the robot"
    )
    heading_filter: HeadingFilterConfig = HeadingFilterConfig()


class SafetyConfig(BaseModel):
    """DESIGN.md section 8: when the loop must send zero velocity."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    frame_timeout_s: float = Field(0.5, gt=0, description="no fresh frame for this long: stop")
    lost_timeout_s: float = Field(0.5, gt=0, description="robot not seen for this long: stop")
    # benchmarks/orient_confidence.py, workshop, default model: headings under 0.5 err by
    # 47 degrees (median), over 0.7 by 2.4.
    min_heading_confidence: float = Field(
        0.5, ge=0, le=1, description="below this mean resultant length the heading is a guess"
    )
    unsure_timeout_s: float = Field(
        0.3, ge=0, description="unsure headings for this long: stop (shorter: hold the command)"
    )
    # A robot stopped because its heading is unclear sees the same view until it moves:
    # after a standstill, turning slowly on the spot (no travel) gives the network other
    # views; 0 keeps it standing until give_up_s.
    unsure_turn_after_s: float = Field(1.0, ge=0, description="standstill before the turn")
    unsure_turn_omega_radps: float = Field(0.3, ge=0, le=1.0)
    corridor_sizes: float = Field(
        2.5, gt=0, description="farther than this from the path (robot sizes): stop for good"
    )
    # The wander's stop (camservo.stall): a box that stands still while the robot is told
    # to move is a detector latched on to something else or a blocked robot; it latches.
    # Over 0.4 m of travel (1.6 s of the wanders at 0.25 m/s) the box moved 0.13 widths or
    # more in every window that was on the robot, and under 0.05 only with a false box in
    # it (benchmarks/wander_stall.py). 0 widths turns the check off.
    stall_travel_m: float = Field(
        0.4, gt=0, le=5, description="commanded travel with a still box that means a stall"
    )
    stall_box_widths: float = Field(
        0.05, ge=0, le=1, description="a box that moved less than this many widths is still"
    )
    give_up_s: float = Field(
        10.0, gt=0, description="stopped for a fault this long without recovery: end the run"
    )
    # A robot that flickers between fault and motion (a heading confident for a frame,
    # then not) has not recovered: only this long without a fault ends the give-up count.
    recovered_after_s: float = Field(
        2.0, ge=0, description="fault-free this long: a later fault starts a new give-up count"
    )
    max_accel_mps2: float = Field(1.0, gt=0, description="limit on every change of speed")
    max_alpha_radps2: float = Field(4.0, gt=0, description="limit on every change of turn rate")

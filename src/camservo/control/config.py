"""Gains, limits and safety bounds of path following (one block of the deployment YAML).

Every value is finite and bounded above: a config value must never switch a safety stop
off (an infinite timeout) or make a limit limit nothing. Each maximum says why it is there.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from camservo.config import ConfigModel
from camservo.control.flip_gate import FlipGateConfig
from camservo.control.heading_filter import HeadingFilterConfig

# Gains past these saturate omega at its limit for any error worth correcting: the law
# turns bang-bang, which no tuning wants (the defaults sit 5 or more times below it).
MAX_GAIN = 20.0
# The longest a robot may drive without a fresh frame, a detection or a sure heading: at
# the 1.5 m/s top speed that is 1.5 m blind (20 cm at the 0.2 m/s cruise); a camera too
# slow to show the robot once a second cannot servo it anyway.
MAX_BLIND_S = 1.0


class FollowerConfig(ConfigModel):
    """The line follower, the corner turn and the switching between them.

    Distances are in robot sizes: a pixel is more metres far from the camera than near
    it, and the robot's apparent size measures that locally (the projective compensation).
    With compensate_projection off, one fixed size is used everywhere: the paper's plain
    image-space controller.
    """

    v_mps: float = Field(
        0.2, gt=0, le=1.5, description="cruise speed on a segment; 1.5 is past any indoor robot"
    )
    # A cross-track error in the camera's depth direction looks up to about 3 times
    # smaller in the picture than one across it (the robot's size does not show that
    # foreshortening), so the gain is sized for the foreshortened case: on office_1's far
    # segment k_cross 2.0 left a slow, lightly damped swing of 11 cm.
    k_cross: float = Field(
        4.0, ge=0, le=MAX_GAIN, description="rad/s per robot size of cross-track error"
    )
    k_heading: float = Field(1.5, ge=0, le=MAX_GAIN, description="rad/s per rad of heading error")
    k_cross_d: float = Field(
        0.3, ge=0, le=MAX_GAIN, description="rad/s per robot size/s (the D term)"
    )
    # A PD law holds the robot off the line by k_heading / k_cross times any bias of the
    # heading estimate (measured: 8 to 10 degrees on office_1's segment away from the
    # camera, 8 cm on the floor). The integral term removes that steady offset; with
    # these gains the linearised loop's slowest pole is about 3 s at 0.2 m/s (README).
    k_cross_i: float = Field(
        1.0,
        ge=0,
        le=MAX_GAIN,
        description="rad/s per robot size x second of cross-track error (I term)",
    )
    max_i_omega_radps: float = Field(
        0.4,
        ge=0,
        le=1.0,
        description="the I term's share of omega is clamped here (anti-windup); it removes "
        "a steady offset, more than 1 rad/s is steering",
    )
    slow_heading_rad: float = Field(
        math.radians(45),
        gt=0,
        le=math.pi,
        description="speed falls to zero at this heading error; pi: only when facing back",
    )
    max_omega_radps: float = Field(
        1.2, gt=0, le=6, description="top turn rate; 6 rad/s is past any wheeled base here"
    )
    turn_omega_radps: float = Field(
        0.8, gt=0, le=6, description="top rate of the corner turn; 6 as max_omega_radps"
    )
    k_turn: float = Field(
        2.0, gt=0, le=MAX_GAIN, description="corner turn: rad/s per rad still to go"
    )
    min_turn_omega_radps: float = Field(
        0.15,
        ge=0,
        le=1.0,
        description="so small turns still finish; faster, a 2-degree turn overshoots",
    )
    aligned_rad: float = Field(
        math.radians(2),
        gt=0,
        le=math.radians(30),
        description="turn done within this; 30 degrees off is not along the segment",
    )
    corner_reach_sizes: float = Field(
        0.0,
        ge=0,
        le=10,
        description="switch to the turn this many sizes before the corner; 10 cuts corners "
        "longer than any path segment drawn here",
    )
    approach_sizes: float = Field(
        1.0,
        gt=0,
        le=10,
        description="slow down over the last this many sizes before each corner; 10 as "
        "corner_reach_sizes",
    )
    compensate_projection: bool = True
    size_smoothing: float = Field(0.2, gt=0, le=1, description="EMA weight of a new box size")
    point: Literal["centre", "bottom_centre"] = Field(
        "centre", description="the point of the box that stands for the robot"
    )
    heading_filter: HeadingFilterConfig = HeadingFilterConfig()
    flip_gate: FlipGateConfig = FlipGateConfig()


class SafetyConfig(ConfigModel):
    """DESIGN.md section 8: when the loop must send zero velocity."""

    frame_timeout_s: float = Field(
        0.5,
        gt=0,
        le=MAX_BLIND_S,
        description="no fresh frame for this long: stop; at most 1 s of driving blind",
    )
    lost_timeout_s: float = Field(
        0.5,
        gt=0,
        le=MAX_BLIND_S,
        description="robot not seen for this long: stop; at most 1 s of driving blind",
    )
    # benchmarks/orient_confidence.py, workshop, default model: headings under 0.5 err by
    # 47 degrees (median), over 0.7 by 2.4.
    min_heading_confidence: float = Field(
        0.5, ge=0, le=1, description="below this mean resultant length the heading is a guess"
    )
    unsure_timeout_s: float = Field(
        0.3,
        ge=0,
        le=MAX_BLIND_S,
        description="unsure headings for this long: stop (shorter: hold the command); at "
        "most 1 s of steering on a guess",
    )
    # A robot stopped because its heading is unclear sees the same view until it moves:
    # after a standstill, turning slowly on the spot (no travel) gives the network other
    # views; 0 keeps it standing until give_up_s.
    unsure_turn_after_s: float = Field(
        1.0,
        ge=0,
        le=60,
        description="standstill before the turn; a minute standing is a run given up",
    )
    unsure_turn_omega_radps: float = Field(
        0.3, ge=0, le=1.0, description="the slow turn; faster, the network sees a blur"
    )
    corridor_sizes: float = Field(
        2.5,
        gt=0,
        le=10,
        description="farther than this from the path (robot sizes): stop, and for good "
        "when it lasts corridor_latch_s; 10 sizes off is a robot not on the path at all",
    )
    # A passer-by hiding the robot can be taken for it for a few frames (the workshop's
    # minibot trials: a 6 x 8 px box on a person 2 sizes above the hidden robot). The
    # robot is stopped at once either way; only a box that stays off the path is a robot
    # that really left it.
    corridor_latch_s: float = Field(
        0.5,
        ge=0,
        le=MAX_BLIND_S,
        description="off the corridor this long: stop for good (0: at once)",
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
        10.0,
        gt=0,
        le=600,
        description="stopped for a fault this long without recovery: end the run; 10 "
        "minutes stopped is a run nobody is watching",
    )
    # A robot that flickers between fault and motion (a heading confident for a frame,
    # then not) has not recovered: only this long without a fault ends the give-up count.
    recovered_after_s: float = Field(
        2.0,
        ge=0,
        le=60,
        description="fault-free this long: a later fault starts a new give-up count; at "
        "most a minute, or the give-up count never restarts",
    )
    max_accel_mps2: float = Field(
        1.0,
        gt=0,
        le=5,
        description="limit on every change of speed; 5 m/s2 (half a g) is past what a "
        "wheeled base does without slipping, so more limits nothing",
    )
    max_alpha_radps2: float = Field(
        4.0,
        gt=0,
        le=20,
        description="limit on every change of turn rate; 20 rad/s2 reaches the 6 rad/s top "
        "rate in 0.3 s, more limits nothing",
    )

"""Scripted drives for recordings: the simulator's stand-in for a person with a joystick.

A drive is part of the simulated world, like the operator it replaces, so it may look at
the robot's true ground pose to keep it inside the room's drive area. Nothing in the
pipeline does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from camservo.angles import wrap_pi
from camservo.config import load_config
from camservo.errors import CamservoError
from camservo.sim.motion import UnicycleState
from camservo.types import Twist

DriveScript = Callable[[float, UnicycleState], Twist]
"""(time_s, true ground state) -> the command to send now."""


def straight(v_mps: float = 0.3) -> DriveScript:
    return lambda t_s, state: Twist(v_mps, 0.0)


def spin(omega_radps: float = 1.0) -> DriveScript:
    return lambda t_s, state: Twist(0.0, omega_radps)


def square(side_s: float = 4.0, v_mps: float = 0.3, omega_radps: float = 1.0) -> DriveScript:
    """Straight for side_s, then a quarter turn open loop, and again."""
    turn_s = (math.pi / 2.0) / omega_radps

    def drive(t_s: float, state: UnicycleState) -> Twist:
        phase = t_s % (side_s + turn_s)
        return Twist(v_mps, 0.0) if phase < side_s else Twist(0.0, omega_radps)

    return drive


def random_wander(
    area: tuple[float, float, float, float],
    seed: int = 0,
    v_mps: float = 0.35,
    omega_radps: float = 1.2,
) -> DriveScript:
    """Straight lines with random turns; turns back toward the middle near the area's edge."""
    rng = np.random.default_rng(seed)
    x_lo, y_lo, x_hi, y_hi = area
    centre = ((x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0)
    plan = {"turn_until_s": -1.0, "target_yaw": 0.0, "next_turn_s": float(rng.uniform(2, 6))}

    def drive(t_s: float, state: UnicycleState) -> Twist:
        outside = not (x_lo <= state.x_m <= x_hi and y_lo <= state.y_m <= y_hi)
        if t_s >= plan["turn_until_s"] and (outside or t_s >= plan["next_turn_s"]):
            if outside:
                home = math.atan2(centre[1] - state.y_m, centre[0] - state.x_m)
                plan["target_yaw"] = home + float(rng.uniform(-0.6, 0.6))
            else:
                plan["target_yaw"] = state.yaw_rad + float(rng.uniform(-math.pi, math.pi))
            err = float(wrap_pi(plan["target_yaw"] - state.yaw_rad))
            plan["turn_until_s"] = t_s + abs(err) / omega_radps
            plan["next_turn_s"] = plan["turn_until_s"] + float(rng.uniform(2, 6))
        if t_s < plan["turn_until_s"]:
            err = float(wrap_pi(plan["target_yaw"] - state.yaw_rad))
            return Twist(0.0, math.copysign(omega_radps, err))
        return Twist(v_mps, 0.0)

    return drive


class DriveSegment(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    v_mps: float = 0.0
    omega_radps: float = 0.0
    seconds: float = Field(gt=0)


class DrivePlan(BaseModel):
    """A drive file: segments of constant Twist, one after the other, then stop."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    segments: list[DriveSegment] = Field(min_length=1)


def segments(plan: DrivePlan) -> DriveScript:
    ends_s = np.cumsum([seg.seconds for seg in plan.segments])

    def drive(t_s: float, state: UnicycleState) -> Twist:
        i = int(np.searchsorted(ends_s, t_s, side="right"))
        if i >= len(plan.segments):
            return Twist(0.0, 0.0)
        return Twist(plan.segments[i].v_mps, plan.segments[i].omega_radps)

    return drive


DRIVES = ("straight", "spin", "square", "random", "FILE.yaml")


def make_drive(name: str, area: tuple[float, float, float, float], seed: int) -> DriveScript:
    """A built-in drive by name, or a drive file (YAML with `segments:`) by path."""
    if name.endswith((".yaml", ".yml")):
        return segments(load_config(Path(name), DrivePlan))
    if name == "straight":
        return straight()
    if name == "spin":
        return spin()
    if name == "square":
        return square()
    if name == "random":
        return random_wander(area, seed)
    raise CamservoError(f"drive script {name!r} does not exist; drives: {', '.join(DRIVES)}")

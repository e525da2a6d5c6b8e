"""A scripted passer-by: one person who steps between the camera and the robot, stands
in the line of sight, and walks on (issue 26's trials of a robot hidden for a moment).

The crossing is planned when it starts, from where the robot is then: the person walks
in from the side, square to the line of sight, to a point `gap_m` in front of the robot
towards the camera, stands there facing the camera for `stand_s`, and walks on out the
other side. Before and after, the person is out of the room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camservo.sim.config import PasserByConfig

Point = tuple[float, float]


@dataclass(frozen=True)
class Crossing:
    start_xy_m: Point
    stand_xy_m: Point
    end_xy_m: Point
    t0_s: float
    walk_s: float  # from the side to the standing point, and again from there on
    stand_s: float
    facing_camera_rad: float


def plan_crossing(
    cfg: PasserByConfig, robot_xy_m: Point, camera_xy_m: Point, t0_s: float
) -> Crossing:
    """The crossing in front of the robot where it stands now, seen from the camera."""
    robot, camera = np.array(robot_xy_m), np.array(camera_xy_m)
    towards = camera - robot
    length_m = float(np.linalg.norm(towards))
    # A camera straight above the robot: any side will do.
    d = towards / length_m if length_m > 1e-6 else np.array([1.0, 0.0])
    across = np.array([-d[1], d[0]])
    stand = robot + d * min(cfg.gap_m, 0.8 * length_m)
    return Crossing(
        start_xy_m=_point(stand - across * cfg.walk_m),
        stand_xy_m=_point(stand),
        end_xy_m=_point(stand + across * cfg.walk_m),
        t0_s=t0_s,
        walk_s=cfg.walk_m / cfg.speed_mps,
        stand_s=cfg.stand_s,
        facing_camera_rad=math.atan2(d[1], d[0]),
    )


def crossing_pose(c: Crossing, t_s: float) -> tuple[float, float, float] | None:
    """(x_m, y_m, yaw_rad) of the person at t_s; None while out of the room."""
    tau = t_s - c.t0_s
    start, stand, end = (np.array(p) for p in (c.start_xy_m, c.stand_xy_m, c.end_xy_m))
    walking_yaw = math.atan2(*(end - start)[::-1])
    if tau < 0 or tau > 2 * c.walk_s + c.stand_s:
        return None
    if tau < c.walk_s:
        x, y = start + (stand - start) * (tau / c.walk_s)
        return float(x), float(y), walking_yaw
    if tau < c.walk_s + c.stand_s:
        return c.stand_xy_m[0], c.stand_xy_m[1], c.facing_camera_rad
    x, y = stand + (end - stand) * ((tau - c.walk_s - c.stand_s) / c.walk_s)
    return float(x), float(y), walking_yaw


def _point(p: np.ndarray) -> Point:
    return float(p[0]), float(p[1])

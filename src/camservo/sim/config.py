"""Typed configuration of the simulator (one section of a deployment's YAML file)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from camservo.config import ROBOT_NAME, ConfigModel, Seed
from camservo.errors import CamservoError
from camservo.sim.robots import get_robot
from camservo.sim.rooms import ROOMS, WALL_CLEARANCE_M

# A camera looking closer to straight down (or up) than this has no "up" in its picture:
# its view matrix is made from the cross product of the view direction and the vertical.
MIN_TILT_FROM_VERTICAL_RAD = math.radians(0.5)
MIN_EYE_TO_TARGET_M = 0.1


class _Strict(ConfigModel):
    """A misspelt key in a YAML file is an error, not silently ignored; numbers finite."""


class CameraConfig(_Strict):
    width_px: int = Field(640, ge=32, le=4096)
    height_px: int = Field(480, ge=24, le=4096)
    fps: float = Field(30.0, gt=0, le=240)
    hfov_deg: float = Field(60.0, gt=10, lt=150)
    eye_m: tuple[float, float, float] | None = Field(
        None, description="camera position in the room; the room's own tripod if unset"
    )
    target_m: tuple[float, float, float] | None = Field(
        None, description="the point the camera looks at; the room's own if unset"
    )
    distortion_k1: float = Field(0.0, ge=0.0, le=0.3, description="barrel distortion, 0 = none")
    noise_std_dn: float = Field(0.0, ge=0.0, le=50.0, description="sensor noise, 8-bit levels")
    jpeg_quality: int | None = Field(None, ge=5, le=100, description="JPEG artefacts if set")


class MotionConfig(_Strict):
    max_v_mps: float = Field(0.7, gt=0)
    max_omega_radps: float = Field(3.0, gt=0)
    max_accel_mps2: float = Field(1.0, gt=0)
    max_alpha_radps2: float = Field(6.0, gt=0)
    lag_tau_s: float = Field(0.12, ge=0)
    latency_s: float = Field(0.08, ge=0, le=2.0)
    slip_std: float = Field(0.03, ge=0, le=0.5)
    substep_s: float = Field(1.0 / 120.0, gt=0, le=0.1)
    pivot_x_m: float | None = Field(
        None,
        ge=-2.0,
        le=2.0,
        description="the point the robot turns about, metres ahead of its URDF origin "
        "(negative: behind); None: the robot's own (longbot: its rear axle)",
    )


class PasserByConfig(_Strict):
    """One person who steps between the camera and the robot, stands in the line of
    sight, and walks on (camservo.sim.passer_by)."""

    at_s: float = Field(
        ge=0, le=86_400, description="after the robot is put down (or the start), seconds"
    )
    gap_m: float = Field(0.4, gt=0, le=3, description="in front of the robot, towards the camera")
    stand_s: float = Field(2.0, ge=0, le=60, description="standing in the line of sight")
    walk_m: float = Field(1.2, gt=0, le=10, description="walked in from the side, and on")
    speed_mps: float = Field(1.0, gt=0, le=3, description="walking speed")


# The room's floor holds a handful: each robot is rendered alone again per frame (its
# unoccluded silhouette), so every robot costs a render.
MAX_ROBOTS = 4


def _robot_model(robot: str) -> str:
    try:
        get_robot(robot)
    except CamservoError as err:
        raise ValueError(str(err)) from err
    return robot


class OtherRobotConfig(_Strict):
    """One more robot in the room, beside the first: its own body, motion and command
    channel. It is driven by whoever sends to its key, and stands still otherwise."""

    name: str = Field(pattern=ROBOT_NAME, description="e.g. robot2")
    robot: str = Field("turtlebot2", description="a built-in robot or a path to a URDF")
    start_xy_m: tuple[float, float] = Field(description="where it stands, on the floor")
    start_yaw_deg: float | None = Field(None, description="random (seeded) if unset")
    # Checked as a Zenoh key by `sim serve`, on the wire it serves (camservo.sim.serve).
    key: str | None = Field(
        None, min_length=1, description="its cmd_vel key under `sim serve`; unset: NAME/cmd_vel"
    )
    pivot_x_m: float | None = Field(
        None, ge=-2.0, le=2.0, description="the point it turns about; None: the robot's own"
    )

    @field_validator("robot")
    @classmethod
    def _robot_exists(cls, robot: str) -> str:
        return _robot_model(robot)

    @property
    def cmd_key(self) -> str:
        return self.key or f"{self.name}/cmd_vel"


class SimConfig(_Strict):
    room: str = "office_1"
    robot: str = Field(
        "turtlebot2", description="turtlebot2, husky, longbot, minibot, or a path to a URDF"
    )
    robot_name: str = Field(
        "robot1",
        pattern=ROBOT_NAME,
        description="the first robot's name in the ground truth",
    )
    others: list[OtherRobotConfig] = Field(
        [], max_length=MAX_ROBOTS - 1, description="more robots in the room, each its own"
    )
    seed: Seed = 0
    clock: Literal["lockstep", "realtime"] = "lockstep"
    camera: CameraConfig = CameraConfig()
    motion: MotionConfig = MotionConfig()
    actors: bool = True
    passer_by: PasserByConfig | None = None
    lighting_drift: bool = True
    render_windows: bool = Field(
        True,
        description="render only windows about what moves, over the still room rendered "
        "once a lighting step (the same pixels, a fraction of the time); off: whole frames",
    )
    start_xy_m: tuple[float, float] | None = None
    start_yaw_deg: float | None = None

    @field_validator("room")
    @classmethod
    def _room_exists(cls, room: str) -> str:
        if room not in ROOMS:
            raise ValueError(f"room {room!r} does not exist; rooms: {', '.join(ROOMS)}")
        return room

    @field_validator("robot")
    @classmethod
    def _robot_exists(cls, robot: str) -> str:
        return _robot_model(robot)

    @model_validator(mode="after")
    def _fits_the_room(self) -> SimConfig:
        room = ROOMS[self.room]
        eye = self.camera.eye_m or room.camera_eye_m
        target = self.camera.target_m or room.camera_target_m
        check_camera_pose(eye, target)
        if self.start_xy_m is not None:
            _check_on_floor("start_xy_m", self.start_xy_m, self.room)
        names = [self.robot_name] + [o.name for o in self.others]
        keys = [o.cmd_key for o in self.others]
        for what, values in (("name", names), ("key", keys)):
            twice = sorted({v for v in values if values.count(v) > 1})
            if twice:
                raise ValueError(f"robots: each needs its own {what}; {', '.join(twice)} twice")
        for i, other in enumerate(self.others):
            _check_on_floor(f"others[{i}] ({other.name}): start_xy_m", other.start_xy_m, self.room)
        return self


def _check_on_floor(what: str, xy_m: tuple[float, float], room_name: str) -> None:
    room, c = ROOMS[room_name], WALL_CLEARANCE_M
    x, y = xy_m
    if not (c <= x <= room.size_x_m - c and c <= y <= room.size_y_m - c):
        raise ValueError(
            f"{what} ({x:g}, {y:g}) is not on the floor of {room_name} "
            f"(x {c:g} to {room.size_x_m - c:g} m, y {c:g} to {room.size_y_m - c:g} m)"
        )


def check_camera_pose(eye_m: tuple[float, ...], target_m: tuple[float, ...]) -> None:
    """Raise ValueError unless the camera at eye_m looking at target_m has a picture: the
    two apart, and the view not straight up or down."""
    d = [t - e for t, e in zip(target_m, eye_m, strict=True)]
    length_m = math.hypot(*d)
    if length_m < MIN_EYE_TO_TARGET_M:
        raise ValueError(
            f"camera: eye_m {list(eye_m)} and target_m {list(target_m)} are "
            f"{length_m:g} m apart, at least {MIN_EYE_TO_TARGET_M:g} m needed"
        )
    if math.hypot(d[0], d[1]) < length_m * math.sin(MIN_TILT_FROM_VERTICAL_RAD):
        raise ValueError(
            f"camera: from eye_m {list(eye_m)} to target_m {list(target_m)} is straight up "
            "or down; tilt it, the picture needs an up"
        )

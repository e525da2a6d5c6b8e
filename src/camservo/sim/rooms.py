"""The paper's five rooms (its Fig. 4 and section V-A), as data.

Room frame: the floor spans x in [0, size_x_m], y in [0, size_y_m]; z is up. The camera
stands on a tripod near the wall y = 0, about 2.3 m high, looking into the room. The
robot is kept inside `drive_area` (x_lo, y_lo, x_hi, y_hi), which lies in view.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from camservo.errors import CamservoError

Rgb = tuple[int, int, int]
# Keep the robot's centre this far inside the walls (the start too).
WALL_CLEARANCE_M = 0.6


@dataclass(frozen=True)
class Surface:
    pattern: str  # a key of camservo.sim.textures.PATTERNS
    colours: tuple[Rgb, ...]
    tile_m: float  # metres of floor or wall one texture repeat covers


@dataclass(frozen=True)
class Prop:
    """A piece of clutter: `kind` is a key of camservo.sim.scene.PROP_MODELS."""

    kind: str
    x_m: float
    y_m: float
    yaw_deg: float = 0.0
    scale: float = 1.0
    variant: int = 0


@dataclass(frozen=True)
class ActorPath:
    """A people-sized actor walking back and forth between two floor points."""

    start_xy_m: tuple[float, float]
    end_xy_m: tuple[float, float]
    speed_mps: float = 1.0
    pause_s: float = 4.0
    clothes_rgb: Rgb = (60, 70, 120)
    phase_s: float = 0.0


@dataclass(frozen=True)
class Lighting:
    azimuth_deg: float
    elevation_deg: float
    colour: tuple[float, float, float]
    ambient: float
    diffuse: float
    specular: float
    exposure: float = 1.0
    # Lighting drifts: sunlight through windows, lights switched, clouds.
    drift_azimuth_deg: float = 20.0
    drift_exposure: float = 0.1
    drift_period_s: float = 90.0


@dataclass(frozen=True)
class RoomSpec:
    name: str
    title: str
    size_x_m: float
    size_y_m: float
    floor: Surface
    wall: Surface
    lighting: Lighting
    camera_eye_m: tuple[float, float, float]
    camera_target_m: tuple[float, float, float]
    drive_area: tuple[float, float, float, float]
    props: tuple[Prop, ...] = field(default_factory=tuple)
    actors: tuple[ActorPath, ...] = field(default_factory=tuple)
    wall_height_m: float = 2.8


ROOMS: dict[str, RoomSpec] = {
    "office_1": RoomSpec(
        name="office_1",
        title="Office 1",
        size_x_m=7.0,
        size_y_m=8.0,
        floor=Surface("carpet", ((92, 98, 112),), tile_m=1.0),
        wall=Surface("paint", ((214, 206, 188),), tile_m=2.0),
        lighting=Lighting(35, 60, (1.0, 0.96, 0.88), 0.55, 0.45, 0.05),
        camera_eye_m=(3.5, 0.2, 2.3),
        camera_target_m=(3.5, 3.2, 0.0),
        drive_area=(2.3, 2.0, 4.7, 5.0),
        props=(
            Prop("desk", 0.9, 3.0, 90),
            Prop("desk", 0.9, 5.2, 90),
            Prop("chair", 1.7, 3.3, 200, variant=0),
            Prop("chair", 1.7, 5.0, 170, variant=1),
            Prop("shelf", 6.4, 5.8, 0),
            Prop("small_table", 6.2, 2.6, 0),
            Prop("box", 6.2, 2.6, 10, scale=3.0, variant=3),
            Prop("teddy", 5.6, 6.6, 30, scale=6.0),
            Prop("box", 1.0, 7.2, 0, scale=5.0, variant=7),
            Prop("plant", 5.8, 1.6),
            Prop("bin", 1.3, 1.6),
        ),
        actors=(ActorPath((0.8, 6.0), (6.2, 3.8), 1.0, 6.0, (40, 60, 110)),),
    ),
    "workshop": RoomSpec(
        name="workshop",
        title="Workshop",
        size_x_m=14.0,
        size_y_m=16.0,
        floor=Surface("concrete", ((150, 148, 140),), tile_m=2.5),
        wall=Surface("blocks", ((170, 172, 176),), tile_m=2.0),
        lighting=Lighting(-20, 70, (0.9, 0.95, 1.0), 0.6, 0.4, 0.1, exposure=0.95),
        # Shallower and farther: the camera looks across a larger floor.
        camera_eye_m=(7.0, 0.2, 2.3),
        camera_target_m=(7.0, 6.5, 0.0),
        drive_area=(4.9, 4.5, 9.1, 11.0),
        props=(
            Prop("shelf", 1.0, 6.0, 90),
            Prop("shelf", 1.0, 8.0, 90),
            Prop("shelf", 1.0, 10.0, 90),
            Prop("shelf", 13.0, 7.0, 90),
            Prop("desk", 12.6, 10.5, 90),
            Prop("desk", 11.0, 13.5, 0),
            Prop("box", 12.4, 4.0, 20, scale=6.0, variant=11),
            Prop("box", 2.6, 12.5, 45, scale=7.0, variant=12),
            Prop("box", 3.0, 4.0, 0, scale=5.0, variant=13),
            Prop("crate", 10.5, 11.5, 15),
            Prop("crate", 3.5, 11.0, 0),
            Prop("duck", 11.5, 5.5, 120, scale=8.0),
            Prop("cabinet", 7.5, 15.4, 0),
        ),
        actors=(
            ActorPath((2.5, 5.0), (11.5, 9.0), 1.1, 5.0, (150, 80, 30)),
            ActorPath((9.5, 13.0), (5.0, 3.0), 0.9, 8.0, (40, 40, 45), phase_s=1.0),
        ),
    ),
    "empty_room": RoomSpec(
        name="empty_room",
        title="Empty Room",
        size_x_m=6.0,
        size_y_m=7.0,
        floor=Surface("wood_planks", ((176, 140, 100),), tile_m=1.2),
        wall=Surface("paint", ((236, 236, 232),), tile_m=2.0),
        lighting=Lighting(80, 55, (1.0, 1.0, 1.0), 0.6, 0.45, 0.05, drift_exposure=0.05),
        camera_eye_m=(3.0, 0.2, 2.3),
        camera_target_m=(3.0, 3.2, 0.0),
        drive_area=(1.8, 2.0, 4.2, 5.0),
    ),
    "meeting_room": RoomSpec(
        name="meeting_room",
        title="Meeting Room",
        size_x_m=7.0,
        size_y_m=7.0,
        floor=Surface("carpet", ((120, 72, 60),), tile_m=0.8),
        wall=Surface("paint", ((196, 210, 214),), tile_m=2.0),
        lighting=Lighting(150, 65, (1.0, 0.92, 0.82), 0.5, 0.5, 0.08, exposure=1.05),
        camera_eye_m=(3.5, 0.2, 2.3),
        camera_target_m=(3.5, 3.0, 0.0),
        drive_area=(2.3, 2.0, 4.7, 4.4),
        props=(
            Prop("desk", 3.5, 6.0, 0, scale=1.3),
            Prop("chair", 2.5, 5.1, 10),
            Prop("chair", 3.5, 5.1, 0, variant=1),
            Prop("chair", 4.5, 5.1, -10),
            Prop("chair", 5.9, 3.0, 90, variant=1),
            Prop("small_table", 0.8, 2.0, 0),
            Prop("plant", 0.7, 6.2),
            Prop("cabinet", 6.5, 6.4, 0),
            Prop("teddy", 0.8, 2.0, 60, scale=4.0),
        ),
        actors=(ActorPath((6.2, 5.0), (1.0, 3.2), 0.8, 10.0, (120, 30, 40), phase_s=3.0),),
    ),
    "office_2": RoomSpec(
        name="office_2",
        title="Office 2",
        size_x_m=8.0,
        size_y_m=8.0,
        floor=Surface("tiles", ((190, 190, 182), (150, 154, 150)), tile_m=1.2),
        wall=Surface("paint", ((168, 196, 170),), tile_m=2.0),
        lighting=Lighting(-60, 50, (0.95, 1.0, 0.95), 0.5, 0.5, 0.1, exposure=0.9),
        camera_eye_m=(4.0, 0.2, 2.3),
        camera_target_m=(4.0, 3.4, 0.0),
        drive_area=(2.8, 2.3, 5.2, 5.6),
        props=(
            Prop("desk", 1.0, 4.5, 90),
            Prop("desk", 7.0, 4.5, 90),
            Prop("chair", 1.9, 4.2, 180),
            Prop("chair", 6.1, 4.8, 0, variant=1),
            Prop("shelf", 4.0, 7.4, 0),
            Prop("box", 1.2, 6.8, 30, scale=5.0, variant=21),
            Prop("box", 6.8, 2.0, 0, scale=4.0, variant=22),
            Prop("duck", 6.9, 6.5, 200, scale=6.0),
            Prop("bin", 1.2, 2.0),
            Prop("plant", 7.2, 7.2),
        ),
        actors=(ActorPath((7.0, 6.2), (1.0, 2.6), 1.0, 5.0, (70, 110, 70), phase_s=2.0),),
    ),
}


def get_room(name: str) -> RoomSpec:
    if name not in ROOMS:
        raise CamservoError(f"room {name!r} does not exist; rooms: {', '.join(ROOMS)}")
    return ROOMS[name]

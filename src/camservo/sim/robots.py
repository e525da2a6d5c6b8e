"""Which robot to put in the room: the built-in ones, or any URDF given by path."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import pybullet_data

from camservo.errors import CamservoError

ASSETS = resources.files("camservo.sim") / "assets"


@dataclass(frozen=True)
class RobotSpec:
    name: str
    urdf_path: Path
    description: str
    scale: float = 1.0
    # The point the robot turns about on the spot, metres ahead of the URDF's origin (its
    # drive axle; negative: behind). The simulator's state is this point.
    pivot_x_m: float = 0.0


BUILTIN_ROBOTS: dict[str, RobotSpec] = {
    "turtlebot2": RobotSpec(
        "turtlebot2",
        Path(str(ASSETS / "turtlebot2.urdf")),
        "Turtlebot-2-like: round Kobuki base 0.35 m, stacked plates, dark (the paper's robot)",
    ),
    "husky": RobotSpec(
        "husky",
        Path(pybullet_data.getDataPath()) / "husky" / "husky.urdf",
        "Clearpath Husky from pybullet_data: 1.0 x 0.7 m, four wheels, yellow and black",
    ),
    "longbot": RobotSpec(
        "longbot",
        Path(str(ASSETS / "longbot.urdf")),
        "car-like body 0.5 x 0.25 m, blue with an orange bumper; turns about its rear axle",
        pivot_x_m=-0.17,
    ),
    "minibot": RobotSpec(
        "minibot",
        Path(str(ASSETS / "minibot.urdf")),
        "small round robot 0.18 m across (half the turtlebot2), light grey, red sensor",
    ),
}


def get_robot(name_or_path: str) -> RobotSpec:
    """A built-in robot by name, or a URDF file by path (forward must be the URDF's +x)."""
    if name_or_path in BUILTIN_ROBOTS:
        return BUILTIN_ROBOTS[name_or_path]
    path = Path(name_or_path)
    if path.suffix.lower() != ".urdf":
        raise CamservoError(
            f"robot {name_or_path!r} is neither a built-in robot "
            f"({', '.join(BUILTIN_ROBOTS)}) nor a .urdf file"
        )
    if not path.is_file():
        raise CamservoError(f"robot URDF {str(path)!r} does not exist")
    return RobotSpec(path.stem, path.resolve(), f"URDF {path}")

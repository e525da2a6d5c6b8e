"""Builds a room in a PyBullet client: textured floor and walls, clutter, actors, robot.

Everything is kinematic: bodies are placed, never simulated, because the robot's motion
comes from camservo.sim.motion and the renderer is all PyBullet is needed for here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camservo.errors import CamservoError
from camservo.sim._pybullet import pb, pybullet_data, quiet_fds
from camservo.sim.rooms import ActorPath, Prop, RoomSpec, Surface
from camservo.sim.textures import texture_file

Part = tuple[str, tuple[float, ...], tuple[float, float, float], tuple[float, float, float, float]]
"""(shape "box" | "cylinder" | "sphere", size, centre_xyz_m, rgba): a primitive of a prop.

box size is (sx, sy, sz) full extents; cylinder is (radius, height); sphere is (radius,)."""


def _rgba(rgb: tuple[int, int, int], alpha: float = 1.0) -> tuple[float, float, float, float]:
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, alpha)


def _chair(variant: int) -> list[Part]:
    seat = _rgba(((40, 40, 46), (30, 60, 110))[variant % 2])
    metal = _rgba((70, 70, 74))
    return [
        ("cylinder", (0.03, 0.42), (0.0, 0.0, 0.21), metal),
        ("box", (0.5, 0.5, 0.06), (0.0, 0.0, 0.45), seat),
        ("box", (0.06, 0.46, 0.5), (-0.24, 0.0, 0.75), seat),
        ("cylinder", (0.28, 0.03), (0.0, 0.0, 0.03), metal),
    ]


def _plant(variant: int) -> list[Part]:
    return [
        ("cylinder", (0.18, 0.35), (0.0, 0.0, 0.175), _rgba((150, 90, 60))),
        ("sphere", (0.38,), (0.0, 0.0, 0.75), _rgba((50, 110, 50))),
        ("sphere", (0.25,), (0.12, 0.08, 1.08), _rgba((60, 130, 55))),
    ]


def _bin(variant: int) -> list[Part]:
    return [("cylinder", (0.17, 0.42), (0.0, 0.0, 0.21), _rgba((35, 35, 38)))]


def _crate(variant: int) -> list[Part]:
    wood = _rgba((160, 120, 70))
    return [
        ("box", (1.2, 1.0, 0.14), (0.0, 0.0, 0.07), _rgba((120, 90, 50))),
        ("box", (1.1, 0.9, 0.7), (0.0, 0.0, 0.5), wood),
        ("box", (0.9, 0.8, 0.5), (0.05, 0.0, 1.1), _rgba((180, 150, 100))),
    ]


def _cabinet(variant: int) -> list[Part]:
    return [
        ("box", (1.6, 0.45, 1.9), (0.0, 0.0, 0.95), _rgba((120, 122, 128))),
        ("box", (0.02, 0.02, 0.3), (0.0, -0.23, 1.0), _rgba((30, 30, 30))),
    ]


PRIMITIVE_PROPS = {
    "chair": _chair,
    "plant": _plant,
    "bin": _bin,
    "crate": _crate,
    "cabinet": _cabinet,
}
URDF_PROPS = {
    "desk": "table/table.urdf",
    "small_table": "table_square/table_square.urdf",
    "teddy": "teddy_vhacd.urdf",
    "duck": "duck_vhacd.urdf",
    "box": "random_urdfs/{variant:03d}/{variant:03d}.urdf",
}
SDF_PROPS = {"shelf": "kiva_shelf/model.sdf"}
PROP_KINDS = (*PRIMITIVE_PROPS, *URDF_PROPS, *SDF_PROPS)


def yaw_quat(yaw_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


def build_compound(cid: int, parts: list[Part]) -> int:
    """One body from primitives: the first part is the base, the rest fixed links."""
    visuals = []
    for shape, size, _centre, rgba in parts:
        if shape == "box":
            half = [s / 2.0 for s in size]
            vs = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=cid
            )
        elif shape == "cylinder":
            vs = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=size[0],
                length=size[1],
                rgbaColor=rgba,
                physicsClientId=cid,
            )
        else:
            vs = pb.createVisualShape(
                pb.GEOM_SPHERE, radius=size[0], rgbaColor=rgba, physicsClientId=cid
            )
        visuals.append(vs)
    n = len(parts) - 1
    return pb.createMultiBody(
        baseMass=0,
        baseVisualShapeIndex=visuals[0],
        basePosition=parts[0][2],
        linkMasses=[0] * n,
        linkCollisionShapeIndices=[-1] * n,
        linkVisualShapeIndices=visuals[1:],
        linkPositions=[tuple(np.subtract(p[2], parts[0][2])) for p in parts[1:]],
        linkOrientations=[(0, 0, 0, 1)] * n,
        linkInertialFramePositions=[(0, 0, 0)] * n,
        linkInertialFrameOrientations=[(0, 0, 0, 1)] * n,
        linkParentIndices=[0] * n,
        linkJointTypes=[pb.JOINT_FIXED] * n,
        linkJointAxis=[(0, 0, 1)] * n,
        physicsClientId=cid,
    )


def textured_quad(cid: int, corners_m: np.ndarray, surface: Surface, seed: int) -> int:
    """A flat rectangle (4 corners, counter-clockwise seen from its front) with a tiled texture."""
    width_m = float(np.linalg.norm(corners_m[1] - corners_m[0]))
    height_m = float(np.linalg.norm(corners_m[3] - corners_m[0]))
    ru, rv = width_m / surface.tile_m, height_m / surface.tile_m
    normal = np.cross(corners_m[1] - corners_m[0], corners_m[3] - corners_m[0])
    normal = normal / np.linalg.norm(normal)
    vs = pb.createVisualShape(
        pb.GEOM_MESH,
        vertices=[tuple(c) for c in corners_m],
        indices=[0, 1, 2, 0, 2, 3],
        uvs=[(0, 0), (ru, 0), (ru, rv), (0, rv)],
        normals=[tuple(normal)] * 4,
        physicsClientId=cid,
    )
    body = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=vs, physicsClientId=cid)
    tex = pb.loadTexture(
        str(texture_file(surface.pattern, *surface.colours, seed=seed)), physicsClientId=cid
    )
    pb.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=(1, 1, 1, 1), physicsClientId=cid)
    return body


def build_shell(cid: int, room: RoomSpec) -> None:
    """Floor and the three walls the camera can see (the one behind it is left out)."""
    lx, ly, h = room.size_x_m, room.size_y_m, room.wall_height_m
    textured_quad(
        cid, np.array([[0, 0, 0], [lx, 0, 0], [lx, ly, 0], [0, ly, 0]], float), room.floor, 1
    )
    walls = [
        [[0, ly, 0], [lx, ly, 0], [lx, ly, h], [0, ly, h]],  # far wall, facing -y
        [[0, 0, 0], [0, ly, 0], [0, ly, h], [0, 0, h]],  # left wall, facing +x
        [[lx, ly, 0], [lx, 0, 0], [lx, 0, h], [lx, ly, h]],  # right wall, facing -x
    ]
    for i, corners in enumerate(walls):
        textured_quad(cid, np.array(corners, float), room.wall, 10 + i)


def _body_min_z(cid: int, body: int) -> float:
    z = pb.getAABB(body, -1, physicsClientId=cid)[0][2]
    for j in range(pb.getNumJoints(body, physicsClientId=cid)):
        z = min(z, pb.getAABB(body, j, physicsClientId=cid)[0][2])
    return z


def place_on_floor(cid: int, body: int, x_m: float, y_m: float, yaw_rad: float) -> None:
    pb.resetBasePositionAndOrientation(body, (0, 0, 0), yaw_quat(yaw_rad), physicsClientId=cid)
    lift = -_body_min_z(cid, body)
    pb.resetBasePositionAndOrientation(
        body, (x_m, y_m, lift), yaw_quat(yaw_rad), physicsClientId=cid
    )


def load_prop(cid: int, prop: Prop) -> int:
    yaw = math.radians(prop.yaw_deg)
    if prop.kind in PRIMITIVE_PROPS:
        body = build_compound(cid, PRIMITIVE_PROPS[prop.kind](prop.variant))
    elif prop.kind in URDF_PROPS:
        rel = URDF_PROPS[prop.kind].format(variant=prop.variant)
        with quiet_fds():
            body = pb.loadURDF(
                rel, useFixedBase=True, globalScaling=prop.scale, physicsClientId=cid
            )
    elif prop.kind in SDF_PROPS:
        with quiet_fds():
            body = pb.loadSDF(SDF_PROPS[prop.kind], globalScaling=prop.scale, physicsClientId=cid)[
                0
            ]
    else:
        raise CamservoError(
            f"prop kind {prop.kind!r} does not exist; kinds: {', '.join(PROP_KINDS)}"
        )
    place_on_floor(cid, body, prop.x_m, prop.y_m, yaw)
    return body


def build_actor(cid: int, clothes_rgb: tuple[int, int, int]) -> int:
    """A people-sized figure, 1.75 m tall, facing +x."""
    clothes = _rgba(clothes_rgb)
    trousers = _rgba((40, 40, 50))
    skin = _rgba((205, 160, 130))
    parts: list[Part] = [
        ("box", (0.22, 0.36, 0.14), (0.0, 0.0, 0.9), trousers),
        ("box", (0.24, 0.42, 0.56), (0.0, 0.0, 1.22), clothes),
        ("box", (0.16, 0.14, 0.84), (0.0, 0.11, 0.42), trousers),
        ("box", (0.16, 0.14, 0.84), (0.0, -0.11, 0.42), trousers),
        ("box", (0.1, 0.08, 0.6), (0.0, 0.26, 1.2), clothes),
        ("box", (0.1, 0.08, 0.6), (0.0, -0.26, 1.2), clothes),
        ("sphere", (0.11,), (0.0, 0.0, 1.63), skin),
    ]
    return build_compound(cid, parts)


def actor_pose(actor: ActorPath, t_s: float) -> tuple[float, float, float]:
    """(x_m, y_m, yaw_rad) of an actor walking back and forth, pausing at each end."""
    start, end = np.array(actor.start_xy_m), np.array(actor.end_xy_m)
    length_m = float(np.linalg.norm(end - start))
    walk_s = length_m / actor.speed_mps
    period_s = 2.0 * (walk_s + actor.pause_s)
    tau = (t_s + actor.phase_s) % period_s
    direction = (end - start) / length_m
    if tau < walk_s:
        pos, heading = start + direction * actor.speed_mps * tau, direction
    elif tau < walk_s + actor.pause_s:
        pos, heading = end, direction
    elif tau < 2 * walk_s + actor.pause_s:
        pos, heading = (
            end - direction * actor.speed_mps * (tau - walk_s - actor.pause_s),
            -direction,
        )
    else:
        pos, heading = start, -direction
    return float(pos[0]), float(pos[1]), math.atan2(heading[1], heading[0])


@dataclass
class RobotBody:
    body: int
    lift_m: float


def load_robot(cid: int, urdf_path: Path, scale: float = 1.0) -> RobotBody:
    try:
        with quiet_fds():
            body = pb.loadURDF(str(urdf_path), globalScaling=scale, physicsClientId=cid)
    except pb.error as err:
        raise CamservoError(f"robot URDF {str(urdf_path)!r} could not be loaded: {err}") from err
    pb.resetBasePositionAndOrientation(body, (0, 0, 0), (0, 0, 0, 1), physicsClientId=cid)
    return RobotBody(body, -_body_min_z(cid, body))


def new_client() -> int:
    with quiet_fds():
        cid = pb.connect(pb.DIRECT)
    pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
    return cid

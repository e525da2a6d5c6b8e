"""The robots in the simulated room: each its own body, motion, commands and silhouette.

A robot's state is the ground point it turns about (its drive axle); its footprint, for
the bumper between robots, is the circle about the middle of its outline seen from above
whose diameter is the outline's longer side: a round robot's own circle, a long robot's
length (its corners reach a little beyond).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from camservo.sim._pybullet import pb
from camservo.sim.motion import CommandQueue, SlipProcess, UnicycleState
from camservo.sim.robots import RobotSpec
from camservo.sim.scene import RobotBody, load_robot, new_client, yaw_quat


@dataclass
class Footprint:
    """The outline's middle, metres ahead of and left of the URDF's origin, and half the
    outline's longer side."""

    ahead_m: float
    left_m: float
    radius_m: float


@dataclass
class SimBody:
    name: str
    spec: RobotSpec
    pivot_x_m: float
    state: UnicycleState
    commands: CommandQueue
    slip: SlipProcess
    main: RobotBody  # in the rendered world
    silhouette_client: int  # a world of its own: its unoccluded, uncropped outline
    silhouette: RobotBody
    footprint: Footprint

    def origin_xy_m(self, state: UnicycleState | None = None) -> tuple[float, float]:
        """Where the URDF's origin is for a state (the state is the turning point)."""
        s = self.state if state is None else state
        return (
            s.x_m - self.pivot_x_m * math.cos(s.yaw_rad),
            s.y_m - self.pivot_x_m * math.sin(s.yaw_rad),
        )

    def footprint_xy_m(self, state: UnicycleState | None = None) -> tuple[float, float]:
        s = self.state if state is None else state
        x, y = self.origin_xy_m(s)
        c, si = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        f = self.footprint
        return x + c * f.ahead_m - si * f.left_m, y + si * f.ahead_m + c * f.left_m

    def place(self, client: int) -> None:
        x_m, y_m = self.origin_xy_m()
        yaw = yaw_quat(self.state.yaw_rad)
        for cid, robot in ((client, self.main), (self.silhouette_client, self.silhouette)):
            pb.resetBasePositionAndOrientation(
                robot.body, (x_m, y_m, robot.lift_m), yaw, physicsClientId=cid
            )

    def close(self) -> None:
        if self.silhouette_client >= 0 and pb.isConnected(self.silhouette_client):
            pb.disconnect(self.silhouette_client)


def load_body(
    client: int,
    name: str,
    spec: RobotSpec,
    pivot_x_m: float,
    state: UnicycleState,
    commands: CommandQueue,
    slip: SlipProcess,
) -> SimBody:
    """The robot loaded into the rendered world and into a silhouette world of its own."""
    main = load_robot(client, spec.urdf_path, spec.scale)
    footprint = _footprint(client, main.body)  # at the origin, facing +x: load_robot's pose
    sil_client = new_client()
    try:
        silhouette = load_robot(sil_client, spec.urdf_path, spec.scale)
    except BaseException:
        pb.disconnect(sil_client)
        raise
    return SimBody(
        name, spec, pivot_x_m, state, commands, slip, main, sil_client, silhouette, footprint
    )


def _footprint(client: int, body: int) -> Footprint:
    links = range(-1, pb.getNumJoints(body, physicsClientId=client))
    boxes = [pb.getAABB(body, link, physicsClientId=client) for link in links]
    x_lo, y_lo = min(b[0][0] for b in boxes), min(b[0][1] for b in boxes)
    x_hi, y_hi = max(b[1][0] for b in boxes), max(b[1][1] for b in boxes)
    return Footprint((x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0, max(x_hi - x_lo, y_hi - y_lo) / 2.0)


def gap_m(a: SimBody, b: SimBody) -> float:
    """The distance between two robots' footprint circles (negative: they overlap)."""
    (ax, ay), (bx, by) = a.footprint_xy_m(), b.footprint_xy_m()
    return math.hypot(ax - bx, ay - by) - a.footprint.radius_m - b.footprint.radius_m


def bumped(body: SimBody, new: UnicycleState, others: list[SimBody]) -> bool:
    """Whether the move to new takes body closer to a robot it touches or overlaps."""
    nx, ny = body.footprint_xy_m(new)
    ox, oy = body.footprint_xy_m()
    for other in others:
        px, py = other.footprint_xy_m()
        reach = body.footprint.radius_m + other.footprint.radius_m
        now, then = math.hypot(nx - px, ny - py), math.hypot(ox - px, oy - py)
        if now < reach and now < then:
            return True
    return False

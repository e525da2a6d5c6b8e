"""`camservo sim serve`: the simulator as its own process behind real interfaces.

Its camera is an HTTP MJPEG stream on 127.0.0.1 (as an IP camera's would be) and it takes
ROS 2 TwistStamped (or Twist) commands from a Zenoh subscriber on cmd_vel, as a robot
behind zenoh-bridge-ros2dds would (wire "bridge") or as a ROS 2 node on rmw_zenoh would
(wire "rmw_zenoh": its key, attachment and liveliness tokens), so the pipeline drives it
exactly as it would drive a real robot. It runs in real time and serves what it can
render; with no valid command for timeout_s the simulated robot stops by itself. Each of
the room's other robots (`sim.others`) listens on its own key (`robot2/cmd_vel`) on the
same wire and stops by itself the same way. Ground truth goes out on its own Zenoh key, as
JSON, for evaluation only: the first robot's fields, and every robot's under "robots".
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh
from pydantic import Field, ValidationError

from camservo.errors import CamservoError
from camservo.interrupt import StopRequest
from camservo.io.mjpeg import MjpegServer
from camservo.io.zenoh_link import (
    CmdVelWire,
    CommandSubscription,
    ZenohConfig,
    open_session,
    sample_twist,
)
from camservo.sim.config import SimConfig
from camservo.sim.world import Simulation
from camservo.truth import GroundTruth
from camservo.types import STOP, Twist

SIM_NODE_NAME = "camservo_sim"


class ServeConfig(CmdVelWire):
    host: str = "127.0.0.1"
    port: int = Field(8090, ge=0, le=65535, description="0: any free port")
    zenoh: ZenohConfig = ZenohConfig(listen=["tcp/127.0.0.1:7447"])
    timeout_s: float = Field(0.5, gt=0, le=10)
    truth_key: str = "camservo/sim/truth"


@dataclass
class ServeStats:
    frames: int = 0
    commands: int = 0
    malformed: int = 0
    timeouts: int = 0
    rate_hz: float = 0.0


def _truth_fields(truth: GroundTruth) -> dict[str, object]:
    return {
        "frame_index": truth.frame_index,
        "t_s": truth.t_s,
        "x_m": truth.x_m,
        "y_m": truth.y_m,
        "yaw_rad": truth.yaw_rad,
        "phi_image_rad": truth.phi_image_rad,
        "box_xyxy_px": list(truth.box.xyxy_px) if truth.box else None,
        "visible_fraction": truth.visible_fraction,
    }


def truth_json(truth: GroundTruth, truths: dict[str, GroundTruth] | None = None) -> bytes:
    """The first robot's truth; with truths, every robot's too, each with its name."""
    fields = _truth_fields(truth)
    if truths is not None:
        fields["robots"] = [{"name": n, **_truth_fields(t)} for n, t in truths.items()]
    return json.dumps(fields).encode()


class _Commands:
    """The newest command for one robot from the Zenoh thread, taken by the simulation
    loop. The robots' _Commands share the stats and the lock that guards them."""

    def __init__(
        self, wire: CmdVelWire, stats: ServeStats, lock: threading.Lock | None = None
    ) -> None:
        self.wire, self.stats = wire, stats
        self.lock = lock or threading.Lock()
        self.pending: Twist | None = None
        self.last_valid_s: float | None = None

    def on_sample(self, sample: zenoh.Sample) -> None:
        try:
            twist = sample_twist(sample, self.wire)
        except CamservoError:
            with self.lock:
                self.stats.malformed += 1
            return
        with self.lock:
            self.pending, self.last_valid_s = twist, time.monotonic()
            self.stats.commands += 1

    def take(self) -> tuple[Twist | None, float | None]:
        with self.lock:
            pending, self.pending = self.pending, None
            return pending, self.last_valid_s


def robot_wires(sim_config: SimConfig, cfg: ServeConfig) -> dict[str, CmdVelWire]:
    """Each robot's cmd_vel: the first on cfg's key, the others on their own, all on
    cfg's wire and message type."""
    wires: dict[str, CmdVelWire] = {sim_config.robot_name: cfg}
    for other in sim_config.others:
        try:
            wires[other.name] = CmdVelWire(
                key=other.cmd_key,
                msg_type=cfg.msg_type,
                wire=cfg.wire,
                ros_domain_id=cfg.ros_domain_id,
            )
        except ValidationError as err:
            problem = err.errors()[0]["msg"].removeprefix("Value error, ")
            raise CamservoError(f"robot {other.name}'s key {other.cmd_key!r}: {problem}") from err
    keys = [w.wire_key for w in wires.values()]
    if len(set(keys)) < len(keys):
        raise CamservoError(f"robots: each needs its own cmd_vel key, got {', '.join(keys)}")
    return wires


def subscribe_commands(
    session: zenoh.Session, wire: CmdVelWire, commands: _Commands, robot: str | None = None
) -> CommandSubscription:
    """A simulated robot's cmd_vel subscriber on its wire, feeding commands. Under
    rmw_zenoh each robot is a node of its own."""
    node = SIM_NODE_NAME if robot is None else f"{SIM_NODE_NAME}_{robot}"
    return CommandSubscription(session, wire, node, commands.on_sample)


def stream_server(host: str, port: int) -> MjpegServer:
    """The MJPEG server on host:port; an unknown host or a port in use is one line."""
    try:
        return MjpegServer(host, port)
    except OSError as err:  # socket.gaierror included: an unknown host
        reason = err.strerror or str(err) or type(err).__name__
        if isinstance(err, socket.gaierror):
            reason = f"unknown host ({reason})"
        raise CamservoError(f"camera stream {host}:{port} cannot be served: {reason}") from err


def serve(
    sim_config: SimConfig,
    cfg: ServeConfig,
    stop: StopRequest,
    on_ready: Callable[[str], None] | None = None,
    on_rate: Callable[[ServeStats], None] | None = None,
) -> ServeStats:
    """Run until stop is requested; returns what was served.

    on_ready gets the stream's URL once serving; on_rate gets the stats every 2 s.
    """
    stats = ServeStats()
    wires = robot_wires(sim_config, cfg)
    lock = threading.Lock()
    commands = {name: _Commands(wire, stats, lock) for name, wire in wires.items()}
    # The stream and the session first: a port in use fails before the slow world builds.
    server = stream_server(cfg.host, cfg.port)
    try:
        session = open_session(cfg.zenoh)
    except BaseException:
        server.close()
        raise
    try:
        with Simulation(sim_config.model_copy(update={"clock": "realtime"})) as sim:
            subscriptions = [subscribe_commands(session, c.wire, c, n) for n, c in commands.items()]
            truth_pub = session.declare_publisher(cfg.truth_key)
            if on_ready is not None:
                on_ready(server.url)
            _run(sim, server, truth_pub, commands, cfg.timeout_s, stop, on_rate)
            for subscription in subscriptions:
                subscription.undeclare()
    finally:
        server.close()
        session.close()
    return stats


def _run(
    sim: Simulation,
    server: MjpegServer,
    truth_pub: zenoh.Publisher,
    commands: dict[str, _Commands],
    timeout_s: float,
    stop: StopRequest,
    on_rate: Callable[[ServeStats], None] | None,
) -> None:
    stats = next(iter(commands.values())).stats
    moving = dict.fromkeys(commands, False)
    many = len(commands) > 1
    t0, n0 = time.monotonic(), 0
    while not stop.requested:
        for name, robot_commands in commands.items():
            moving[name] = _take_command(sim, name, robot_commands, moving[name], timeout_s)
        _, render = sim.capture()
        server.publish(render.image_bgr)
        truth_pub.put(truth_json(render.truth, render.truths if many else None))
        stats.frames += 1
        if time.monotonic() - t0 >= 2.0:
            stats.rate_hz = (stats.frames - n0) / (time.monotonic() - t0)
            t0, n0 = time.monotonic(), stats.frames
            if on_rate is not None:
                on_rate(stats)


def _take_command(
    sim: Simulation, robot: str, commands: _Commands, moving: bool, timeout_s: float
) -> bool:
    """Give the robot its newest command, or stop it when nobody commands it; whether it
    is commanded to move now."""
    twist, last_valid_s = commands.take()
    if twist is not None:
        sim.command(twist, robot)
        return not twist.is_zero
    if moving and (last_valid_s is None or time.monotonic() - last_valid_s > timeout_s):
        sim.command(STOP, robot)  # nobody is commanding: the robot's own safety stop
        with commands.lock:
            commands.stats.timeouts += 1
        return False
    return moving

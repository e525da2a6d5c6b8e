"""Opening a deployment's devices: the `devices:` block, with the command line's on top.

`open_devices` is the one place that turns the block into a camera, a robot link and an
operator; the CLI, the page and the demo open them here (the trials open the simulator's
own with `camservo.sim.devices.open_sim_devices`; a benchmark may assemble `Devices`).
On every way out the robot is stopped, the link and the camera are closed, and a
simulator started for the purpose ends.
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from pathlib import Path

import yaml

from camservo.deployment import DeploymentConfig
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, ignore
from camservo.io.base import RobotLink
from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.devices import (
    ConsoleOperator,
    DeviceKind,
    Devices,
    DevicesConfig,
    Operator,
    RobotEntry,
)
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.sim.config import SimConfig
from camservo.sim.devices import open_sim_devices

CLI = "from camservo.cli.main import main; main()"


def override_devices(
    cfg: DevicesConfig,
    kind: DeviceKind | None = None,
    camera: str | None = None,
    zenoh_connect: list[str] | None = None,
    key: str | None = None,
    zenoh: dict[str, object] | None = None,
    msg_type: str | None = None,
    wire: str | None = None,
    ros_domain_id: int | None = None,
) -> DevicesConfig:
    """The block with the command line's choices on top (None keeps the block's); a
    camera means a real one.

    zenoh: fields of the robot link's ZenohConfig (credentials, TLS files, a config file).
    msg_type, wire, ros_domain_id: the robot link's message (ZenohLinkConfig's fields).
    """
    data = cfg.model_dump()
    if camera is not None:
        data["kind"] = "real"
        data["camera"] = {**(data["camera"] or {}), "source": camera}
    if kind is not None:
        data["kind"] = kind
    if zenoh_connect:
        data["robot"]["zenoh"]["connect"] = list(zenoh_connect)
    if key is not None:
        data["robot"]["key"] = key
    message = {"msg_type": msg_type, "wire": wire, "ros_domain_id": ros_domain_id}
    data["robot"].update({name: value for name, value in message.items() if value is not None})
    data["robot"]["zenoh"].update(zenoh or {})
    return DevicesConfig.model_validate(data)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _message_args(link: ZenohLinkConfig) -> list[str]:
    """`sim serve`'s flags for the message the link sends: its robot must decode it."""
    return [
        *("--key", link.key, "--msg-type", link.msg_type, "--wire", link.wire),
        *("--ros-domain-id", str(link.ros_domain_id)),
    ]


class SimService:
    """`camservo sim serve` with the deployment's simulator settings, in a child process.

    link: the robot link that will drive it; its simulated robot takes that link's key,
    message type, wire and ROS domain."""

    def __init__(
        self,
        sim: SimConfig,
        ready_timeout_s: float = 120.0,
        link: ZenohLinkConfig | None = None,
    ) -> None:
        self.http_port, zenoh_port = _free_port(), _free_port()
        self.zenoh_endpoint = f"tcp/127.0.0.1:{zenoh_port}"
        self.camera_url = f"http://127.0.0.1:{self.http_port}/stream.mjpg"
        self._dir = tempfile.TemporaryDirectory(prefix="camservo-sim-service-")
        cfg_file = Path(self._dir.name) / "sim.yaml"
        cfg_file.write_text(yaml.safe_dump(sim.model_dump(mode="json")))
        args = ["sim", "serve", "--config", str(cfg_file), "--port", str(self.http_port)]
        args += ["--zenoh-listen", self.zenoh_endpoint, *_message_args(link or ZenohLinkConfig())]
        self.proc = subprocess.Popen(
            [sys.executable, "-c", CLI, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,  # Ctrl-C at the terminal reaches us; we end it
        )
        self.lines: deque[str] = deque(maxlen=50)
        self._ready = threading.Event()
        threading.Thread(target=self._read, name="sim-service-output", daemon=True).start()
        try:
            self._wait_ready(ready_timeout_s)
        except BaseException:  # a Ctrl-C too: the child has its own session, end it
            self.close()
            raise

    def _wait_ready(self, ready_timeout_s: float) -> None:
        deadline = time.monotonic() + ready_timeout_s
        while not self._ready.wait(0.1):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                last = self.lines[-1] if self.lines else "no output"
                raise CamservoError(f"the simulator did not start serving: {last}")

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            if line.startswith("camera http"):
                self._ready.set()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._dir.cleanup()


class ServiceDevices(Devices):
    """A real-world pair of devices on a simulator service, which ends with them."""

    def __init__(self, devices: Devices, service: SimService) -> None:
        super().__init__(
            devices.camera, devices.robot, devices.operator, devices.robot_name, devices.others
        )
        self.service = service

    def close(self) -> None:
        try:
            super().close()
        finally:
            self.service.close()


def open_real(
    camera: CameraConfig,
    link: ZenohLinkConfig,
    operator: Operator,
    robots: list[RobotEntry] | None = None,
) -> Devices:
    """A camera and a robot link per robot (one Zenoh session for all), opened together:
    nothing is left open if any fails. robots: none or empty: one robot on link.key."""
    source = OpenCvCamera(camera)
    opened: list[ZenohRobotLink] = []
    try:
        entries = robots or [RobotEntry(name="robot1", key=link.key)]
        for entry in entries:
            session = opened[0].session if opened else None
            opened.append(ZenohRobotLink(link.model_copy(update={"key": entry.key}), session))
        others = {e.name: k for e, k in zip(entries[1:], opened[1:], strict=True)}
        return Devices(source, opened[0], operator, entries[0].name, others)
    except BaseException:
        for k in reversed(opened):  # the first owns the session: closed last
            k.close()
        source.close()
        raise


LISTENER_WAIT_S = 1.0  # how long a link may take to learn of a subscriber that is there
_POLL_S = 0.02


def nobody_listens(link: ZenohLinkConfig) -> str:
    """The warning for a link whose key no subscriber matches, and what to check."""
    zenoh = link.zenoh
    where = f"config {str(zenoh.config_file)!r}" if zenoh.config_file else f"{zenoh.connect or []}"
    return (
        f"nothing subscribes to '{link.key}' ({link.msg_type}, wire {link.wire}, ROS domain "
        f"{link.ros_domain_id}, via {where}): the robot will not move. Check that the robot's "
        "zenoh-bridge-ros2dds, its rmw_zenoh router or camservo robot-agent runs and is "
        "reachable there, with the same key, message type, wire and domain"
    )


def warn_if_nobody_listens(
    robot: RobotLink, link: ZenohLinkConfig, events: EventSink, wait_s: float = LISTENER_WAIT_S
) -> bool:
    """Before anything moves: wait up to wait_s for a subscriber to match the link's key
    (Zenoh's matching status, `RobotLink.reachable`); one warning if none does.

    Whether one listens. The steps stop the robot while none does; this says why early."""
    deadline = time.monotonic() + wait_s
    while not robot.reachable:
        if time.monotonic() >= deadline:
            events(Message("devices", nobody_listens(link), "warn"))
            return False
        time.sleep(_POLL_S)
    return True


def open_devices(
    cfg: DeploymentConfig,
    events: EventSink = ignore,
    operator: Operator | None = None,
    **sim_operator: object,
) -> Devices:
    """The devices of cfg.devices, as a context manager that leaves the robot stopped.

    operator: who runs the steps; by default the simulated operator in the in-process
    simulator (`sim_operator`: its settings) and the person at the console elsewhere."""
    kind = cfg.devices.kind
    if kind == "sim":
        settings = {
            "turns": cfg.spin.turns,
            "noise_px": cfg.spin.operator_noise_px,
            "seed": cfg.sim.seed,
            "point": cfg.follow.point,
            **sim_operator,
        }
        devices = open_sim_devices(cfg.sim, **settings)
        if operator is not None:
            devices.operator = operator
        _check_sim_robots(cfg, devices.sim.robot_names, devices)
        devices.models = _models(cfg)
        return devices
    operator = operator if operator is not None else ConsoleOperator(cfg.spin.turns, events)
    link = cfg.devices.robot
    if kind == "real":
        assert cfg.devices.camera is not None  # DevicesConfig checks it
        devices = open_real(cfg.devices.camera, link, operator, cfg.devices.robots)
    else:
        devices = _open_service(cfg.sim, link, operator)
        _check_sim_robots(cfg, list(devices.links), devices)
    devices.models = _models(cfg)
    try:
        warn_if_nobody_listens(devices.robot, link_of(devices, link), events)
    except BaseException:
        devices.close()
        raise
    return devices


def sim_robots(sim: SimConfig, first_key: str) -> list[RobotEntry]:
    """The simulator's robots, the first on first_key (the deployment's robot link's)."""
    robots = [RobotEntry(name=sim.robot_name, model=_model_of(sim.robot), key=first_key)]
    others = [RobotEntry(name=o.name, model=_model_of(o.robot), key=o.cmd_key) for o in sim.others]
    return robots + others


def _model_of(robot: str) -> str:
    """A built-in robot's name, or a URDF file's name without its folder and suffix."""
    return Path(robot).stem[:64]


def robot_entries(cfg: DeploymentConfig) -> list[RobotEntry]:
    """The deployment's robots, as listed or as its simulator has them; else one."""
    if cfg.devices.robots:
        return list(cfg.devices.robots)
    if cfg.devices.kind != "real":
        return sim_robots(cfg.sim, cfg.devices.robot.key)
    return [RobotEntry(name="robot1", key=cfg.devices.robot.key)]


def _models(cfg: DeploymentConfig) -> dict[str, str]:
    return {e.name: e.model for e in robot_entries(cfg) if e.model}


def _check_sim_robots(cfg: DeploymentConfig, names: list[str], devices: Devices) -> None:
    """A devices.robots list with the simulator must name the simulator's robots."""
    listed = [r.name for r in cfg.devices.robots]
    if listed and listed != names:
        devices.close()
        raise CamservoError(
            f"devices.robots names {listed}, but the simulator's robots are {names} "
            "(sim.robot_name and sim.others)"
        )


def link_of(devices: Devices, link: ZenohLinkConfig) -> ZenohLinkConfig:
    """The config the devices' link was opened with (a service's: its own endpoint)."""
    return devices.robot.cfg if isinstance(devices.robot, ZenohRobotLink) else link


def _open_service(sim: SimConfig, link: ZenohLinkConfig, operator: Operator) -> Devices:
    service = SimService(sim, link=link)  # it runs in real time
    try:
        zenoh = ZenohConfig(connect=[service.zenoh_endpoint], listen=[])
        link = link.model_copy(update={"zenoh": zenoh})
        robots = sim_robots(sim, link.key)
        devices = open_real(CameraConfig(source=service.camera_url), link, operator, robots)
    except BaseException:
        service.close()
        raise
    return ServiceDevices(devices, service)

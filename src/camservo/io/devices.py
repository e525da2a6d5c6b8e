"""What a step runs on: a camera, a robot link and an operator, chosen by the deployment.

`DevicesConfig` is the deployment's `devices:` block; `camservo.deploy.devices` opens it.
`Devices` is what every step that moves the robot takes, whatever world it runs in: the
in-process simulator, `camservo sim serve`, or a real camera and robot. `Operator` is
what a person does during the steps (place the robot, say a spin is done, draw the boxes,
the geofence and the path); the console, the page and the simulated operator implement it.
"""

from __future__ import annotations

import abc
import queue
import sys
import threading
from dataclasses import dataclass, field
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.config import ROBOT_NAME
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, ignore
from camservo.interrupt import stopping
from camservo.io.base import ClosedOnExit, FrameSource, RobotLink
from camservo.io.camera import CameraConfig
from camservo.io.zenoh_link import ZenohConfig, ZenohKey, ZenohLinkConfig
from camservo.paths import DeploymentPaths

DeviceKind = Literal["sim", "sim_service", "real"]
POLL_S = 0.1  # how often a wait for the operator looks for a stop signal


MAX_ROBOTS = 4


class RobotEntry(BaseModel):
    """One robot of several in the picture: its name, its model and its cmd_vel key."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=ROBOT_NAME, description="e.g. robot2")
    model: str = Field(
        "", max_length=64, description="its model, the detector's class; empty: the only one"
    )
    key: ZenohKey = Field(description="its cmd_vel key, e.g. robot2/cmd_vel")


class DevicesConfig(BaseModel):
    """Where frames come from and where commands go.

    sim: the in-process lockstep simulator of the deployment's `sim:` block;
    sim_service: that simulator as `camservo sim serve` in a child process, real time,
    reached through its MJPEG stream and Zenoh exactly as a real robot;
    real: `camera` (any OpenCV source) and `robot` (ROS 2 cmd_vel over Zenoh).

    robots: several robots in the picture (camservo.fleet), each on its own key over
    the `robot:` link's settings; empty: one robot on `robot.key`. The simulator's robots
    are its `sim:` block's (robot_name and others)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    kind: DeviceKind = "sim"
    camera: CameraConfig | None = Field(None, description="real: the camera")
    # A client of the robot's router (rmw_zenohd, zenoh-bridge-ros2dds) or of its agent:
    # two peers that listen nowhere, each connected to one router, did not reach each
    # other here (zenoh 1.10); a client gets whatever the router routes to it.
    robot: ZenohLinkConfig = ZenohLinkConfig(
        zenoh=ZenohConfig(mode="client", connect=["tcp/127.0.0.1:7447"], listen=[])
    )
    robots: list[RobotEntry] = Field(
        [], max_length=MAX_ROBOTS, description="several robots: name, model, key each"
    )

    @model_validator(mode="after")
    def _real_needs_a_camera(self) -> DevicesConfig:
        if self.kind == "real" and self.camera is None:
            raise ValueError("kind real needs camera.source (a USB index, URL or video file)")
        for what in ("name", "key"):
            values = [getattr(r, what) for r in self.robots]
            twice = sorted({v for v in values if values.count(v) > 1})
            if twice:
                raise ValueError(f"robots: {what} {twice[0]!r} is listed twice")
        return self


class Operator(abc.ABC):
    """The person who runs the steps. What they must do by hand is an abstract method;
    what they may have done beforehand (drawn a file) defaults to a one-line error."""

    @abc.abstractmethod
    def robot_placed(self, place: int, places: int) -> bool:
        """Block until the robot stands at the next spin place; False ends the procedure."""

    @abc.abstractmethod
    def spin_finished(self, elapsed_s: float) -> bool:
        """Polled on every frame of a spin (elapsed_s 0 on its first): made its turns?"""

    def draw_spin_boxes(self, deploy: DeploymentPaths, events: EventSink = ignore) -> None:
        """Boxes on each spin's first and last frame into deploy.spin_annotations."""
        events(
            Message(
                "spin",
                f"next, draw a box on each spin's first and last frame (camservo gui, Spins "
                f"panel) into {deploy.spin_annotations}",
            )
        )

    def draw_more_spin_boxes(
        self, deploy: DeploymentPaths, requests: list[tuple[int, int]], events: EventSink = ignore
    ) -> int:
        """One more box for each (spin, frame) of requests into the spin's more_boxes in
        deploy.spin_annotations; how many were drawn (none by default: the label step then
        says which frames want one)."""
        return 0

    def draw_geofence(self, deploy: DeploymentPaths) -> None:
        """The geofence into deploy.geofence, on the camera's picture."""
        deploy.require(deploy.geofence, "drawing the geofence (camservo gui)")

    def draw_path(self, deploy: DeploymentPaths) -> None:
        """The path into deploy.path_file, on the camera's picture."""
        deploy.require(deploy.path_file, "drawing the path (camservo gui)")

    def start_follow(self, deploy: DeploymentPaths) -> None:  # noqa: B027 - nothing to do
        """The robot stands at the path's start (a person has put it there)."""

    def measure_follow(self) -> dict[str, float]:
        """What the operator measured of the run just ended, beyond the loop's own
        figures (the simulator: cross-track error on the floor); nothing by default."""
        return {}


class ConsoleOperator(Operator):
    """The person at the keyboard: Enter to start a spin, Enter again when it is done.

    A stop signal (Ctrl-C, SIGTERM, SIGHUP) while it waits for Enter ends the spins, as
    q would: nobody has to press a key for the process to stop."""

    def __init__(self, turns: int, say: EventSink = ignore) -> None:
        self.turns, self.say = turns, say
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read_stdin, daemon=True).start()

    def _read_stdin(self) -> None:
        for line in sys.stdin:
            self.lines.put(line.strip())
        self.lines.put("q")  # stdin closed: nobody is there to go on

    def robot_placed(self, place: int, places: int) -> bool:
        self.say(
            Message(
                "spin",
                f"place {place + 1}/{places}: put the robot where the camera sees it whole, "
                "clear of people, then press Enter to spin it (q and Enter to finish)",
            )
        )
        answer = self._next_line()
        if answer.lower() != "q":
            self.say(
                Message(
                    "spin",
                    f"spinning: press Enter when it has made {self.turns} full turns and "
                    "faces as it did at the start",
                )
            )
        return answer.lower() != "q"

    def _next_line(self) -> str:
        while not stopping():
            try:
                return self.lines.get(timeout=POLL_S)
            except queue.Empty:
                pass
        return "q"

    def spin_finished(self, elapsed_s: float) -> bool:
        try:
            self.lines.get_nowait()
        except queue.Empty:
            return False
        return True


class AbsentOperator(Operator):
    """Nobody there: the camera and the robot run unattended (a benchmark, the page's own
    devices before a step brings its operator). No spin starts; a path must exist."""

    def robot_placed(self, place: int, places: int) -> bool:
        return False

    def spin_finished(self, elapsed_s: float) -> bool:
        return True


@dataclass
class TimedOperator(Operator):
    """Each spin ends after spin_s; the robot is expected to be in place already."""

    spin_s: float

    def __post_init__(self) -> None:
        if not self.spin_s > 0 or self.spin_s == float("inf"):
            raise CamservoError(f"spin time must be a positive number of seconds: {self.spin_s}")

    def robot_placed(self, place: int, places: int) -> bool:
        return True

    def spin_finished(self, elapsed_s: float) -> bool:
        return elapsed_s >= self.spin_s


@dataclass
class Devices(ClosedOnExit):
    """A camera, a robot link and an operator; closing stops the robot first, always.

    With several robots, `robot` is the first one's link, `robot_name` its name,
    `others` the links of the rest by name, and `models` each one's model."""

    camera: FrameSource
    robot: RobotLink
    operator: Operator
    robot_name: str = "robot1"
    others: dict[str, RobotLink] = field(default_factory=dict)
    models: dict[str, str] = field(default_factory=dict)  # each robot's model, where known

    @property
    def links(self) -> dict[str, RobotLink]:
        """Every robot's link by name, the first robot's first."""
        return {self.robot_name: self.robot, **self.others}

    def close(self) -> None:
        errors: list[Exception] = []
        try:
            for link in [*self.others.values(), self.robot]:
                try:
                    link.close()  # sends zero
                except Exception as err:  # every link is closed before the first error
                    errors.append(err)
        finally:
            self.camera.close()
        if errors:
            raise errors[0]

"""A ROS 2 robot over Zenoh: Twist or TwistStamped CDR on a key, as the ROS 2 bridges carry.

zenoh-bridge-ros2dds maps the ROS 2 topic /cmd_vel to the Zenoh key `cmd_vel` with the
plain CDR payload, so a robot running the bridge takes these commands with no ROS on this
machine. The link re-sends the last command at a fixed rate (a dropped packet is replaced
within a period), and its own watchdog sends zero when the control loop stops calling
`send` for watchdog_s: a hung loop cannot leave the robot driving. Zero also goes out on
`stop` and `close`.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field

from camservo.errors import CamservoError
from camservo.io.base import RobotLink
from camservo.io.ros2 import TwistType, twist_to_cdr
from camservo.types import STOP, Twist


class ZenohConfig(BaseModel):
    """Where the Zenoh session connects and listens; or a Zenoh config file for the rest
    (TLS, access control, ...). By default it listens on loopback only and does not scout
    by multicast."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    mode: Literal["peer", "client"] = "peer"
    connect: list[str] = Field(default_factory=list, description='e.g. ["tcp/192.168.1.20:7447"]')
    listen: list[str] = Field(default_factory=lambda: ["tcp/127.0.0.1:0"])
    multicast_scouting: bool = False
    config_file: Path | None = Field(None, description="a Zenoh JSON5 config; overrides the above")


def open_session(cfg: ZenohConfig) -> zenoh.Session:
    try:
        if cfg.config_file is not None:
            conf = zenoh.Config.from_file(str(cfg.config_file))
        else:
            conf = zenoh.Config()
            conf.insert_json5("mode", json.dumps(cfg.mode))
            conf.insert_json5("connect/endpoints", json.dumps(cfg.connect))
            conf.insert_json5("listen/endpoints", json.dumps(cfg.listen))
            conf.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast_scouting))
        return zenoh.open(conf)
    except Exception as err:  # zenoh raises its own ZError for bad endpoints and files
        where = cfg.config_file or f"connect {cfg.connect}, listen {cfg.listen}"
        raise CamservoError(f"Zenoh session ({where}) could not open: {err}") from err


class ZenohLinkConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    key: str = "cmd_vel"
    msg_type: TwistType = "Twist"
    zenoh: ZenohConfig = ZenohConfig()
    repeat_hz: float = Field(10.0, gt=0, le=200)
    watchdog_s: float = Field(0.5, gt=0, le=10)
    max_v_mps: float = Field(0.7, gt=0)
    max_omega_radps: float = Field(3.0, gt=0)


class ZenohRobotLink(RobotLink):
    def __init__(self, cfg: ZenohLinkConfig, session: zenoh.Session | None = None) -> None:
        self.cfg = cfg
        self._own_session = session is None
        self.session = open_session(cfg.zenoh) if session is None else session
        self.publisher = self.session.declare_publisher(cfg.key)
        self._lock = threading.Lock()
        self._last: Twist = STOP
        self._last_call_s = time.monotonic()
        self.sent_count = 0
        self.watchdog_stops = 0
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._repeat, name="zenoh-cmd-repeat", daemon=True)
        self._thread.start()

    def _publish(self, twist: Twist) -> None:
        self.publisher.put(twist_to_cdr(twist, self.cfg.msg_type, time.time()))
        self.sent_count += 1

    def send(self, twist: Twist) -> Twist:
        sent = twist.clipped(self.cfg.max_v_mps, self.cfg.max_omega_radps)
        with self._lock:
            if self._closed.is_set():
                raise CamservoError("the Zenoh robot link is closed")
            self._last, self._last_call_s = sent, time.monotonic()
            self._publish(sent)
        return sent

    def _repeat(self) -> None:
        period_s = 1.0 / self.cfg.repeat_hz
        while not self._closed.wait(period_s):
            with self._lock:
                stale = time.monotonic() - self._last_call_s > self.cfg.watchdog_s
                if stale and not self._last.is_zero:
                    self._last = STOP
                    self.watchdog_stops += 1
                self._publish(self._last)

    def close(self) -> None:
        if self._closed.is_set():
            return
        with self._lock:
            self._last = STOP
            self._closed.set()
            self._publish(STOP)
        self._thread.join(timeout=2.0)
        self.publisher.undeclare()
        if self._own_session:
            self.session.close()

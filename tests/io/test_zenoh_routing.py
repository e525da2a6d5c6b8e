"""The deployment's default robot link reaches a robot behind a Zenoh router: the
topology of rmw_zenohd or zenoh-bridge-ros2dds, with the robot's subscriber a peer of
the router that listens nowhere."""

import json
import time

import zenoh

from camservo.io.devices import DevicesConfig
from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, ZenohRobotLink, open_session
from camservo.types import Twist
from netutil import free_port


def router(port: int) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def test_the_default_link_reaches_a_peer_subscriber_behind_a_router():
    port = free_port()
    hub = router(port)
    where = f"tcp/127.0.0.1:{port}"
    robot = open_session(ZenohConfig(connect=[where], listen=[]))
    got: list[Twist] = []
    sub = robot.declare_subscriber(
        "cmd_vel", lambda s: got.append(cdr_to_twist(s.payload.to_bytes()))
    )
    default = DevicesConfig().robot
    cfg = default.model_copy(
        update={"zenoh": default.zenoh.model_copy(update={"connect": [where]})}
    )
    link = ZenohRobotLink(cfg)
    try:
        deadline = time.monotonic() + 5.0
        while not got and time.monotonic() < deadline:
            link.send(Twist(0.3, 0.1))
            time.sleep(0.05)
        assert link.reachable
    finally:
        link.close()
        time.sleep(0.2)
        sub.undeclare()
        robot.close()
        hub.close()
    assert Twist(0.3, 0.1) in got and got[-1] == Twist(0.0, 0.0)

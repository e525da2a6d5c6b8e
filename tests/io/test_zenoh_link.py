"""The Zenoh robot link against a real Zenoh subscriber on loopback."""

import threading
import time

import pytest
from rosbags.typesys import Stores, get_typestore

from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink, open_session
from camservo.types import Twist
from netutil import free_port

JAZZY = get_typestore(Stores.ROS2_JAZZY)


class Receiver:
    """A robot-side Zenoh peer listening on loopback, recording what arrives."""

    def __init__(self, port, key="cmd_vel", msg_type="TwistStamped"):
        self.session = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
        self.got = []
        self.lock = threading.Lock()
        self.msg_type = msg_type
        self.raw = []
        self.sub = self.session.declare_subscriber(key, self._on)

    def _on(self, sample):
        with self.lock:
            self.raw.append((sample.payload.to_bytes(), sample.attachment))
            self.got.append(
                (time.monotonic(), cdr_to_twist(sample.payload.to_bytes(), self.msg_type))
            )

    def wait_for(self, predicate, timeout_s=3.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if predicate(list(self.got)):
                    return list(self.got)
            time.sleep(0.02)
        raise AssertionError(f"not seen in {timeout_s} s: {self.got[-5:]}")

    def close(self):
        self.session.close()


@pytest.fixture
def robot_side():
    port = free_port()
    rx = Receiver(port)
    yield port, rx
    rx.close()


def link_to(port, **kwargs):
    return ZenohRobotLink(
        ZenohLinkConfig(zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]), **kwargs)
    )


def test_commands_arrive_clipped_and_are_repeated(robot_side):
    port, rx = robot_side
    with link_to(port, repeat_hz=20, max_v_mps=0.5) as link:
        time.sleep(0.3)  # let the peers connect
        assert link.send(Twist(0.9, 0.2)) == Twist(0.5, 0.2)
        got = rx.wait_for(lambda g: sum(1 for _, tw in g if tw == Twist(0.5, 0.2)) >= 4)
        assert all(tw.v_mps <= 0.5 for _, tw in got)


def wait_until(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.02)
    return predicate()


def test_the_link_is_reachable_only_while_a_subscriber_matches_its_key(robot_side):
    port, rx = robot_side
    with link_to(port) as link:
        assert wait_until(lambda: link.reachable)
        rx.sub.undeclare()  # the robot's bridge or agent goes away
        assert wait_until(lambda: not link.reachable)
    assert not link.reachable  # closed: nothing receives


def test_watchdog_sends_zero_when_the_loop_stops_calling(robot_side):
    port, rx = robot_side
    with link_to(port, repeat_hz=20, watchdog_s=0.3) as link:
        time.sleep(0.3)
        link.send(Twist(0.3, 0.0))
        t_sent = time.monotonic()
        got = rx.wait_for(lambda g: g and g[-1][1].is_zero and any(not tw.is_zero for _, tw in g))
        first_zero = next(t for t, tw in got if tw.is_zero and t > t_sent)
        assert first_zero - t_sent < 0.3 + 0.2  # watchdog plus one repeat period and slack
        assert link.watchdog_stops == 1


def test_close_and_stop_send_zero(robot_side):
    port, rx = robot_side
    link = link_to(port, repeat_hz=5)
    time.sleep(0.3)
    link.send(Twist(0.3, 0.1))
    rx.wait_for(lambda g: any(tw == Twist(0.3, 0.1) for _, tw in g))
    link.close()
    got = rx.wait_for(lambda g: g[-1][1].is_zero)
    assert got[-1][1] == Twist(0.0, 0.0)
    link.close()  # twice is fine


def test_the_default_is_twist_stamped_on_the_bridge_wire(robot_side):
    port, rx = robot_side
    with link_to(port) as link:
        assert (link.cfg.msg_type, link.cfg.wire) == ("TwistStamped", "bridge")
        time.sleep(0.3)
        t0_s = time.time()
        link.send(Twist(0.2, -0.4))
        rx.wait_for(lambda g: any(tw == Twist(0.2, -0.4) for _, tw in g))
    with rx.lock:
        raw = [(payload, att) for payload, att in rx.raw if cdr_to_twist(payload).v_mps == 0.2]
    assert all(att is None for _, att in raw)  # the bridge's plain payload
    msg = JAZZY.deserialize_cdr(raw[0][0], "geometry_msgs/msg/TwistStamped")
    assert msg.header.frame_id == "base_link"
    stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    assert t0_s - 0.01 <= stamp_s <= time.time()
    assert (msg.twist.linear.x, msg.twist.angular.z) == (0.2, -0.4)


def test_twist_as_a_setting_on_another_key():
    port = free_port()
    rx = Receiver(port, key="robot1/cmd_vel", msg_type="Twist")
    try:
        with link_to(port, key="robot1/cmd_vel", msg_type="Twist") as link:
            time.sleep(0.3)
            link.send(Twist(0.2, -0.4))
            rx.wait_for(lambda g: any(tw == Twist(0.2, -0.4) for _, tw in g))
        rx.wait_for(lambda g: g[-1][1].is_zero)  # delivery is asynchronous: wait for the zero
        with rx.lock:
            msg = JAZZY.deserialize_cdr(rx.raw[-1][0], "geometry_msgs/msg/Twist")
        assert (msg.linear.x, msg.angular.z) == (0.0, 0.0)  # the zero on close
    finally:
        rx.close()


def test_bad_endpoint_is_one_line():
    from camservo.errors import CamservoError

    with pytest.raises(CamservoError, match="could not open"):
        ZenohRobotLink(ZenohLinkConfig(zenoh=ZenohConfig(listen=["nonsense/1.2.3.4:1"])))

import io
import os
import threading
import time

import pytest
from benchmarks.ros2_parts.rmw_peer import RmwPeer

from camservo.agent.agent import AgentConfig, RobotAgent
from camservo.agent.drivers import Driver, PrintDriver, SerialDriver
from camservo.errors import CamservoError
from camservo.io.rmw_zenoh import Attachment
from camservo.io.ros2 import twist_to_cdr
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink, open_session
from camservo.types import Twist
from netutil import free_port


class RecordingDriver(Driver):
    def __init__(self):
        self.applied = []

    def apply(self, twist):
        self.applied.append((time.monotonic(), twist))


def wait_until(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError("condition not met in time")


@pytest.fixture
def agent_and_port():
    port = free_port()
    driver = RecordingDriver()
    agent = RobotAgent(AgentConfig(zenoh=ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"])), driver)
    yield agent, driver, port
    agent.close()


def controller_link(port, **kwargs):
    cfg = ZenohLinkConfig(zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]), **kwargs)
    return ZenohRobotLink(cfg)


def test_commands_reach_the_driver(agent_and_port):
    agent, driver, port = agent_and_port
    with controller_link(port) as link:
        time.sleep(0.3)
        link.send(Twist(0.3, -0.5))
        wait_until(lambda: any(tw == Twist(0.3, -0.5) for _, tw in driver.applied))
    assert agent.stats.malformed == 0


def test_peer_gone_stops_the_robot_within_the_timeout(agent_and_port):
    agent, driver, port = agent_and_port
    link = controller_link(port, repeat_hz=20, watchdog_s=5.0)
    time.sleep(0.3)
    link.send(Twist(0.3, 0.0))
    wait_until(lambda: agent.stats.received > 2)
    # The controller's process dies: no close, no zero, its session just goes away.
    link._closed.set()
    link.session.close()
    t_gone = time.monotonic()
    wait_until(lambda: agent.stats.timeouts == 1, timeout_s=2.0)
    t_stop = next(t for t, tw in reversed(driver.applied) if tw.is_zero)
    assert t_stop - t_gone < 0.5 + 0.2  # the timeout, one watchdog tick and slack


def test_malformed_payloads_are_counted_and_dropped(agent_and_port):
    agent, driver, port = agent_and_port
    session = open_session(ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
    try:
        pub = session.declare_publisher("cmd_vel")
        time.sleep(0.3)
        for payload in (b"", b"\x00\x01\x00\x00xx", b"\xff" * 100):
            pub.put(payload)
        wait_until(lambda: agent.stats.malformed == 3)
        assert driver.applied == [] and agent.stats.received == 0
    finally:
        session.close()
    with controller_link(port) as link:  # still alive and well
        time.sleep(0.3)
        link.send(Twist(0.1, 0.0))
        wait_until(lambda: agent.stats.received >= 1)


def test_the_agent_takes_twist_stamped_by_default_and_twist_as_a_setting():
    assert AgentConfig().msg_type == "TwistStamped"
    port = free_port()
    driver = RecordingDriver()
    cfg = AgentConfig(zenoh=ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]), msg_type="Twist")
    with RobotAgent(cfg, driver) as agent, controller_link(port, msg_type="Twist") as link:
        time.sleep(0.3)
        link.send(Twist(0.2, 0.1))
        wait_until(lambda: any(tw == Twist(0.2, 0.1) for _, tw in driver.applied))
        assert agent.stats.malformed == 0


@pytest.fixture
def rmw_agent():
    port = free_port()
    driver = RecordingDriver()
    cfg = AgentConfig(zenoh=ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]), wire="rmw_zenoh")
    agent = RobotAgent(cfg, driver)
    yield agent, driver, port
    agent.close()


def test_rmw_zenoh_commands_reach_the_driver(rmw_agent):
    agent, driver, port = rmw_agent
    with controller_link(port, wire="rmw_zenoh") as link:
        wait_until(lambda: link.reachable)
        link.send(Twist(0.3, -0.5))
        wait_until(lambda: any(tw == Twist(0.3, -0.5) for _, tw in driver.applied))
    assert agent.stats.malformed == 0


def test_rmw_zenoh_agent_drops_samples_without_a_good_attachment(rmw_agent):
    agent, driver, port = rmw_agent
    session = open_session(ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
    try:
        pub = session.declare_publisher(agent.cfg.wire_key)
        wait_until(lambda: pub.matching_status.matching)
        payload = twist_to_cdr(Twist(0.2, 0.0), t_s=5.0)
        pub.put(payload)  # a bridge-style publisher on the rmw key: no attachment
        pub.put(payload, attachment=b"\x01" * 32)
        pub.put(payload, attachment=b"sequence_number")
        wait_until(lambda: agent.stats.malformed == 3)
        assert driver.applied == [] and agent.stats.received == 0
        pub.put(payload, attachment=Attachment(1, 5 * 10**9, bytes(16)).to_bytes())
        wait_until(lambda: agent.stats.received == 1)
        assert driver.applied[-1][1] == Twist(0.2, 0.0)
    finally:
        session.close()


def test_rmw_zenoh_agent_shows_its_node_and_subscription(rmw_agent):
    agent, _, port = rmw_agent
    peer = RmwPeer(port, connect=True)
    try:
        wait_until(lambda: sorted(t.kind for t in peer.live_tokens()) == ["MS", "NN"])
        tokens = {t.kind: t for t in peer.live_tokens()}
        zid = str(agent.session.info.zid())
        for token in tokens.values():
            assert (token.zid, token.node_name, token.namespace) == (zid, "camservo_agent", "%")
        sub = tokens["MS"]
        assert (sub.topic, sub.type_name, sub.depth) == (
            "/cmd_vel",
            "geometry_msgs::msg::dds_::TwistStamped_",
            10,
        )
        assert sub.node_id == tokens["NN"].node_id
        agent.close()
        wait_until(lambda: peer.live_tokens() == [])
    finally:
        peer.close()


def test_print_driver_prints_each_command():
    out = io.StringIO()
    PrintDriver(out).apply(Twist(0.25, -1.0))
    assert out.getvalue() == "v_mps=+0.250 omega_radps=-1.000\n"


def test_serial_driver_writes_lines_to_a_pseudo_terminal():
    master, slave = os.openpty()
    try:
        driver = SerialDriver(os.ttyname(slave))
        driver.apply(Twist(0.25, -1.0))
        driver.close()  # stops first
        time.sleep(0.1)
        assert os.read(master, 1000) == b"V 0.250 W -1.000\nV 0.000 W 0.000\n"
    finally:
        os.close(master)
        os.close(slave)


def test_serial_port_that_does_not_exist_is_one_line():
    with pytest.raises(CamservoError, match="serial port '/dev/no-such-tty' cannot be opened"):
        SerialDriver("/dev/no-such-tty")


def first_line(stream, timeout_s):
    """The stream's first line, or "" if none comes in time."""
    lines = []
    reader = threading.Thread(target=lambda: lines.append(stream.readline()), daemon=True)
    reader.start()
    reader.join(timeout_s)
    return lines[0] if lines else ""


@pytest.mark.parametrize("name", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_robot_agent_command_runs_and_stops_on_each_stop_signal(name):
    import signal
    import subprocess
    import sys

    port = free_port()
    code = "from camservo.cli.main import main; main()"
    proc = subprocess.Popen(
        [
            *(sys.executable, "-c", code, "robot-agent"),
            *("--listen", f"tcp/127.0.0.1:{port}", "--msg-type", "TwistStamped"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert first_line(proc.stdout, timeout_s=30).startswith("robot agent:")  # it listens
        with controller_link(port) as link:
            time.sleep(0.5)
            link.send(Twist(0.2, 0.0))
            time.sleep(0.5)
            link.send(Twist(0.2, 0.0))  # still driving when the signal comes
            proc.send_signal(getattr(signal, name))
            out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "v_mps=+0.200" in out
    assert out.rstrip().splitlines()[-2].startswith("v_mps=+0.000")  # stopped on the way out
    assert "malformed" in out.splitlines()[-1]

"""camservo sim serve in its own process, driven over real sockets on loopback."""

import json
import signal
import subprocess
import sys
import threading
import time

import pytest
from benchmarks.ros2_parts.rmw_peer import RmwPeer

from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.ros2 import twist_to_cdr
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink, open_session
from camservo.sim.serve import ServeConfig, ServeStats, _Commands, subscribe_commands
from camservo.types import Twist
from netutil import free_port


@pytest.fixture
def served(tmp_path):
    http_port, zenoh_port = free_port(), free_port()
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(
        "room: empty_room\nactors: false\ncamera: {width_px: 160, height_px: 120, fps: 15}\n"
    )
    code = "from camservo.cli.main import main; main()"
    args = [
        "sim",
        "serve",
        "--config",
        str(cfg),
        "--port",
        str(http_port),
        "--zenoh-listen",
        f"tcp/127.0.0.1:{zenoh_port}",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    session = open_session(ZenohConfig(connect=[f"tcp/127.0.0.1:{zenoh_port}"], listen=[]))
    truths, lock = [], threading.Lock()

    def on_truth(sample):
        with lock:
            truths.append((time.monotonic(), json.loads(sample.payload.to_bytes())))

    sub = session.declare_subscriber("camservo/sim/truth", on_truth)
    deadline = time.monotonic() + 60
    while not truths and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    try:
        yield {
            "url": f"http://127.0.0.1:{http_port}/stream.mjpg",
            "zenoh_port": zenoh_port,
            "session": session,
            "truths": truths,
            "lock": lock,
            "proc": proc,
        }
    finally:
        sub.undeclare()
        session.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def positions_since(served, t0):
    with served["lock"]:
        return [(t, d["x_m"], d["y_m"]) for t, d in served["truths"] if t >= t0]


@pytest.mark.slow
def test_camera_stream_and_cmd_vel_drive_the_served_robot(served):
    assert served["truths"], "the simulator did not start serving"
    with OpenCvCamera(CameraConfig(source=served["url"], give_up_s=20)) as cam:
        frame = cam.read()
        assert frame.image_bgr.shape == (120, 160, 3)
        link_cfg = ZenohLinkConfig(
            zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{served['zenoh_port']}"], listen=[])
        )
        with ZenohRobotLink(link_cfg) as link:
            t0 = time.monotonic()
            while time.monotonic() - t0 < 2.0:
                link.send(Twist(0.4, 0.0))
                cam.read()
                time.sleep(0.05)
        moved = positions_since(served, t0)
        dist = ((moved[-1][1] - moved[0][1]) ** 2 + (moved[-1][2] - moved[0][2]) ** 2) ** 0.5
        assert dist > 0.3


@pytest.mark.slow
def test_served_robot_stops_by_itself_when_commands_stop(served):
    pub = served["session"].declare_publisher("cmd_vel")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.5:
        pub.put(twist_to_cdr(Twist(0.4, 0.0)))
        time.sleep(0.05)
    t_last = time.monotonic()  # the controller dies: no zero, just silence
    time.sleep(2.0)
    after = positions_since(served, t_last + 0.5 + 0.5)  # its timeout, then the robot's lag
    assert len(after) > 5
    drift = ((after[-1][1] - after[0][1]) ** 2 + (after[-1][2] - after[0][2]) ** 2) ** 0.5
    assert drift < 0.02
    before = positions_since(served, t0 + 0.5)
    assert ((before[-1][1] - before[0][1]) ** 2 + (before[-1][2] - before[0][2]) ** 2) ** 0.5 > 0.2


def wait_until(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.02)
    return predicate()


def test_the_served_robots_rmw_zenoh_subscriber_takes_rmw_zenoh_commands():
    """The subscriber serve() declares, on its own (no simulated world needed)."""
    port = free_port()
    cfg = ServeConfig(
        zenoh=ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]), wire="rmw_zenoh", ros_domain_id=5
    )
    assert cfg.msg_type == "TwistStamped"
    stats = ServeStats()
    commands = _Commands(cfg, stats)
    session = open_session(cfg.zenoh)
    subscription = subscribe_commands(session, cfg, commands)
    peer = RmwPeer(port, domain_id=5, connect=True)
    taken = []

    def took(twist):
        taken.append(commands.take()[0])
        return twist in taken

    try:
        connect = ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[])
        link_cfg = ZenohLinkConfig(zenoh=connect, wire="rmw_zenoh", ros_domain_id=5)
        with ZenohRobotLink(link_cfg) as link:
            assert wait_until(lambda: link.reachable)
            link.send(Twist(0.4, 0.1))
            assert wait_until(lambda: took(Twist(0.4, 0.1)))
        assert stats.malformed == 0
        bridge_style = peer.session.declare_publisher(cfg.wire_key)
        bridge_style.put(twist_to_cdr(Twist(0.4, 0.1)))  # no attachment: dropped, counted
        assert wait_until(lambda: stats.malformed == 1)
        tokens = {t.kind: t for t in peer.live_tokens()}
        assert sorted(tokens) == ["MS", "NN"]
        assert (tokens["MS"].node_name, tokens["MS"].domain_id) == ("camservo_sim", 5)
        assert tokens["MS"].type_name == "geometry_msgs::msg::dds_::TwistStamped_"
        subscription.undeclare()
        assert wait_until(lambda: peer.live_tokens() == [])
    finally:
        peer.close()
        session.close()

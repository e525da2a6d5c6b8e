"""Opening the deployment's devices: the command line's robot message onto the block, the
simulator service told the same message, and one warning when nothing hears the link."""

import subprocess
import time

import pytest

from camservo.deploy import devices
from camservo.events import Message, ignore
from camservo.io.base import FrameSource
from camservo.io.devices import DevicesConfig, Operator
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, open_session
from camservo.sim.config import SimConfig
from netutil import free_port


def test_the_message_flags_go_onto_the_robot_block_and_none_keeps_it():
    block = DevicesConfig(robot=ZenohLinkConfig(msg_type="Twist", ros_domain_id=7))
    kept = devices.override_devices(block)
    assert (kept.robot.msg_type, kept.robot.wire, kept.robot.ros_domain_id) == (
        "Twist",
        "bridge",
        7,
    )
    chosen = devices.override_devices(
        block, msg_type="TwistStamped", wire="rmw_zenoh", ros_domain_id=42
    )
    robot = chosen.robot
    assert (robot.msg_type, robot.wire, robot.ros_domain_id) == ("TwistStamped", "rmw_zenoh", 42)
    assert robot.zenoh == block.robot.zenoh and robot.key == block.robot.key


def test_the_simulator_service_takes_the_link_s_message(monkeypatch):
    started, real_popen = [], subprocess.Popen

    def popen(args, **kwargs):
        started.append(args)
        return real_popen(["true"], stdout=subprocess.PIPE, text=True)

    monkeypatch.setattr(devices.subprocess, "Popen", popen)
    monkeypatch.setattr(devices.SimService, "_wait_ready", lambda self, timeout_s: None)
    link = ZenohLinkConfig(
        key="robot1/cmd_vel", msg_type="Twist", wire="rmw_zenoh", ros_domain_id=5
    )
    devices.SimService(SimConfig(), link=link).close()
    args = " ".join(started[0])
    assert " sim serve " in f" {args} "
    for flag in (
        "--key robot1/cmd_vel",
        "--msg-type Twist",
        "--wire rmw_zenoh",
        "--ros-domain-id 5",
    ):
        assert flag in args


class StillCamera(FrameSource):
    def read_within(self, timeout_s):
        return None

    def read(self):
        return None

    def now_s(self):
        return time.monotonic()


class Nobody(Operator):
    def robot_placed(self, place, places):
        return False

    def spin_finished(self, elapsed_s):
        return True


def _real(monkeypatch, port):
    """A deployment whose devices are real: a stand-in camera, a real Zenoh link to port."""
    from camservo.deployment import DeploymentConfig

    monkeypatch.setattr(devices, "OpenCvCamera", lambda cfg: StillCamera())
    robot = ZenohLinkConfig(zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
    block = DevicesConfig(kind="real", camera={"source": "0"}, robot=robot)
    return DeploymentConfig(devices=block)


def test_a_link_nobody_listens_to_warns_once_before_anything_moves(monkeypatch):
    port = free_port()  # nothing listens there
    said = []
    start = time.monotonic()
    with devices.open_devices(_real(monkeypatch, port), said.append, Nobody()):
        assert time.monotonic() - start < devices.LISTENER_WAIT_S + 2.0
        assert len(said) == 1  # said before the devices reach a step, which moves it
    (warning,) = said
    assert isinstance(warning, Message) and warning.level == "warn"
    text = warning.text
    assert "'cmd_vel'" in text and "TwistStamped" in text and "bridge" in text
    assert f"tcp/127.0.0.1:{port}" in text
    assert "zenoh-bridge-ros2dds" in text and "rmw_zenoh" in text and "robot-agent" in text


def test_no_warning_when_a_subscriber_is_there(monkeypatch):
    port = free_port()
    robot_side = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    try:
        subscriber = robot_side.declare_subscriber("cmd_vel", lambda sample: None)
        said = []
        with devices.open_devices(_real(monkeypatch, port), said.append, Nobody()):
            pass
        subscriber.undeclare()
    finally:
        robot_side.close()
    assert said == []


@pytest.mark.parametrize("reachable_after_s", [0.0, 0.3])
def test_the_wait_ends_as_soon_as_a_subscriber_matches(reachable_after_s):
    class Link:
        start = time.monotonic()

        @property
        def reachable(self):
            return time.monotonic() - self.start >= reachable_after_s

    said = []
    assert devices.warn_if_nobody_listens(Link(), ZenohLinkConfig(), said.append)
    assert said == [] and time.monotonic() - Link.start < reachable_after_s + 0.2


@pytest.mark.slow  # about 2 s each: the simulator starts in its own process
@pytest.mark.parametrize(("msg_type", "wire"), [("Twist", "bridge"), ("TwistStamped", "rmw_zenoh")])
def test_the_simulator_service_decodes_what_the_link_sends(msg_type, wire):
    from camservo.deployment import DeploymentConfig
    from camservo.types import Twist

    sim = SimConfig(camera={"width_px": 64, "height_px": 48, "fps": 10}, actors=False)
    robot = ZenohLinkConfig(key="robot1/cmd_vel", msg_type=msg_type, wire=wire, ros_domain_id=3)
    cfg = DeploymentConfig(devices=DevicesConfig(kind="sim_service", robot=robot), sim=sim)
    said = []
    with devices.open_devices(cfg, said.append, Nobody()) as opened:
        for _ in range(5):
            opened.robot.send(Twist(0.1, 0.0))
            time.sleep(0.05)
        service = opened.service
    assert said == []  # its robot listens on the link's key
    (served,) = [line for line in service.lines if line.startswith("served")]
    assert " 0 malformed" in served and " 0 commands" not in served, served


@pytest.mark.slow  # the simulator starts in its own process
def test_the_simulator_service_gives_each_of_its_robots_a_link_on_its_own_key():
    from camservo.deployment import DeploymentConfig
    from camservo.sim.config import OtherRobotConfig

    others = [OtherRobotConfig(name="robot2", start_xy_m=(2.5, 4.5))]
    sim = SimConfig(
        camera={"width_px": 64, "height_px": 48, "fps": 10}, actors=False, others=others
    )
    cfg = DeploymentConfig(devices=DevicesConfig(kind="sim_service"), sim=sim)
    with devices.open_devices(cfg, ignore, Nobody()) as opened:
        assert list(opened.links) == ["robot1", "robot2"]
        link = opened.links["robot2"]
        assert link.cfg.key == "robot2/cmd_vel"
        assert link.session is opened.robot.session
        deadline = time.monotonic() + 5.0
        while not link.reachable and time.monotonic() < deadline:
            time.sleep(0.05)
        assert link.reachable  # the service listens on robot2's own key

"""Issue 25 end to end over loopback: `follow` drives `camservo sim serve` through a Zenoh
router, and a peer decoding as the robot's side of the wire does gets every command,
driving and then zero; and the peers refuse what that side would refuse."""

import time

import pytest
from benchmarks.ros2_parts.peers import BridgePeer
from benchmarks.ros2_parts.rmw_peer import RmwCommandPeer
from benchmarks.ros2_parts.wire_e2e import run_wire

from camservo.io.ros2 import twist_to_cdr
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink, open_session
from camservo.sim.config import SimConfig
from camservo.types import Twist
from netutil import free_port

SIM = SimConfig.model_validate(
    {
        "room": "empty_room",
        "actors": False,
        "seed": 5,
        "camera": {"width_px": 320, "height_px": 240},
    }
)
PEERS = {"rmw_zenoh": RmwCommandPeer, "bridge": BridgePeer}


@pytest.mark.slow
@pytest.mark.parametrize("wire", ["rmw_zenoh", "bridge"])
def test_follow_on_sim_serve_reaches_a_robot_side_peer_of_the_wire(tmp_path, wire):
    def make_peer(where, wire_, msg_type):
        return PEERS[wire](where, msg_type)

    run = run_wire(wire, "TwistStamped", make_peer, tmp_path, SIM, follow_s=6.0)
    peer = run["peer"]
    assert peer["driving"] > 20 and peer["ends_stopped"] and peer["refused"] == 0
    assert all(peer.get("checks", {}).values()), peer.get("checks")
    # The simulated robot took the same commands on its own subscriber, and drove.
    assert run["sim_serve_commands"] >= peer["received"] - 5
    assert run["robot_moved_m"] > 0.05 and run["ok"]


def _listening(port: int):
    return open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))


def test_the_bridge_peer_refuses_twist_bytes_for_a_twiststamped_topic():
    port = free_port()
    sender = _listening(port)
    peer = BridgePeer(f"tcp/127.0.0.1:{port}", "TwistStamped")
    try:
        pub = sender.declare_publisher("cmd_vel")
        time.sleep(0.3)
        pub.put(twist_to_cdr(Twist(0.2, 0.0), "Twist"))
        pub.put(twist_to_cdr(Twist(0.2, 0.0), "TwistStamped", time.time()))
        time.sleep(0.3)
        seen = peer.summary()
    finally:
        peer.close()
        sender.close()
    assert seen["refused"] == 1 and seen["received"] == 1 and not seen["ok"]


def test_the_rmw_peer_refuses_bridge_style_samples_without_an_attachment():
    port = free_port()
    sender = _listening(port)
    peer = RmwCommandPeer(f"tcp/127.0.0.1:{port}")
    bridge_style = ZenohLinkConfig(wire="bridge", key=peer.key)  # its key, no attachment
    link = ZenohRobotLink(bridge_style, session=sender)
    try:
        time.sleep(0.3)
        link.send(Twist(0.2, 0.0))
        time.sleep(0.3)
    finally:
        link.close()
        time.sleep(0.2)
        seen = peer.summary()
        peer.close()
        sender.close()
    assert seen["received"] == 0 and not seen["checks"]["every_sample_has_an_attachment"]
    assert not seen["ok"]

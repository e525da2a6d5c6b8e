"""camservo's commands as rmw_zenoh_cpp carries them: key, attachment, liveliness tokens,
checked byte by byte and against an rmw_zenoh-style subscriber on loopback."""

import itertools
import time

import pytest
from benchmarks.ros2_parts.rmw_peer import RmwPeer, parse_attachment, parse_token, rmw_key
from zenoh.ext import Int64, z_serialize

from camservo.errors import CamservoError
from camservo.io.rmw_zenoh import (
    Attachment,
    RmwTopic,
    entity_token,
    mangle,
    node_token,
    ros_topic_problem,
)
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.types import Twist
from netutil import free_port

TWIST_STAMPED_HASH = "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64"
TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"


def test_data_keys_name_domain_topic_type_and_hash():
    assert RmwTopic("cmd_vel", "TwistStamped").data_key == (
        f"0/cmd_vel/geometry_msgs::msg::dds_::TwistStamped_/{TWIST_STAMPED_HASH}"
    )
    assert RmwTopic("robot1/cmd_vel", "Twist", domain_id=42).data_key == (
        f"42/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}"
    )
    assert RmwTopic("cmd_vel", "Twist").data_key == rmw_key(0, "/cmd_vel", "Twist")


# Sequence number 1 and timestamp 2 as int64 little-endian, the GID's length (16) as one
# LEB128 byte, then the GID.
ATTACHMENT_HEX = "0100000000000000020000000000000010000102030405060708090a0b0c0d0e0f"


def test_attachment_bytes_are_the_released_layout():
    raw = Attachment(1, 2, bytes(range(16))).to_bytes()
    assert raw == bytes.fromhex(ATTACHMENT_HEX)
    assert parse_attachment(raw) == (1, 2, bytes(range(16)))
    big = Attachment(2**40 + 3, 1_765_000_000_123_456_789, b"\xff" * 16).to_bytes()
    assert parse_attachment(big) == (2**40 + 3, 1_765_000_000_123_456_789, b"\xff" * 16)
    assert Attachment.from_bytes(raw) == Attachment(1, 2, bytes(range(16)))


def _string_keyed() -> bytes:
    """What rmw_zenoh_cpp sent before Jazzy 0.2.5: each field behind its name."""
    fields = ("sequence_number", Int64(1), "source_timestamp", Int64(2))
    return z_serialize((*fields, "source_gid", bytes(range(16)))).to_bytes()


@pytest.mark.parametrize(
    "raw",
    [
        b"",
        bytes.fromhex(ATTACHMENT_HEX)[:-1],
        bytes.fromhex(ATTACHMENT_HEX) + b"\x00",
        bytes.fromhex(ATTACHMENT_HEX.replace("020000000000000010", "02000000000000000f")),
        bytes.fromhex(ATTACHMENT_HEX.replace("020000000000000010", "0200000000000000ff")),
        _string_keyed(),
    ],
    ids=["empty", "short", "long", "gid-length-15", "bad-length", "string-keyed"],
)
def test_malformed_attachments_are_one_line_errors(raw):
    with pytest.raises(CamservoError, match="rmw_zenoh attachment") as err:
        Attachment.from_bytes(raw)
    assert "\n" not in str(err.value)


def test_tokens_follow_the_design_doc_layout():
    topic = RmwTopic("robot1/cmd_vel", "TwistStamped", domain_id=3)
    assert node_token(3, "8b2091", 4, "camservo") == "@ros2_lv/3/8b2091/4/4/NN/%/%/camservo"
    assert entity_token(topic, "8b2091", 4, 5, "MP", "camservo") == (
        "@ros2_lv/3/8b2091/4/5/MP/%/%/camservo/%robot1%cmd_vel/"
        f"geometry_msgs::msg::dds_::TwistStamped_/{TWIST_STAMPED_HASH}/::,10:,:,:,,"
    )
    assert mangle("/") == "%" and mangle("") == "%" and mangle("/a/b") == "%a%b"


@pytest.mark.parametrize(
    ("key", "ok"),
    [
        ("cmd_vel", True),
        ("robot1/cmd_vel", True),
        ("_x/y2", True),
        ("1robot/cmd_vel", False),
        ("cmd-vel", False),
        ("a__b", False),
        ("a/@x", False),
    ],
)
def test_rmw_keys_must_be_ros_topic_names(key, ok):
    assert (ros_topic_problem(key) is None) == ok
    if not ok:
        with pytest.raises(ValueError, match="not a ROS 2 topic name"):
            ZenohLinkConfig(key=key, wire="rmw_zenoh")


def rmw_link(port, **kwargs):
    zenoh_cfg = ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[])
    return ZenohRobotLink(ZenohLinkConfig(zenoh=zenoh_cfg, wire="rmw_zenoh", **kwargs))


def wait_until(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.02)
    return predicate()


def test_an_rmw_zenoh_subscriber_takes_the_links_commands():
    port = free_port()
    peer = RmwPeer(port)
    try:
        with rmw_link(port, repeat_hz=20) as link:
            assert wait_until(lambda: link.reachable and len(peer.live_tokens()) == 2)
            t0_ns = time.time_ns()
            link.send(Twist(0.3, -0.4))
            got = peer.wait_for(lambda g: sum(1 for r in g if r.msg.twist.linear.x == 0.3) >= 3)
            zid = str(link.session.info.zid())
        assert wait_until(lambda: peer.live_tokens() == [])  # undeclared when it closes
        assert peer.without_attachment == 0
        assert {r.key for r in got} == {
            f"0/cmd_vel/geometry_msgs::msg::dds_::TwistStamped_/{TWIST_STAMPED_HASH}"
        }
        seqs = [r.sequence_number for r in got]
        assert seqs[0] >= 1 and all(b == a + 1 for a, b in itertools.pairwise(seqs))
        assert len({r.gid for r in got}) == 1 and len(got[0].gid) == 16
        moving = [r for r in got if r.msg.twist.linear.x == 0.3]
        assert (moving[0].msg.twist.angular.z, moving[0].msg.header.frame_id) == (-0.4, "base_link")
        for r in moving:  # the attachment's timestamp is the header's stamp
            stamp_ns = r.msg.header.stamp.sec * 10**9 + r.msg.header.stamp.nanosec
            assert abs(stamp_ns - r.t_ns) < 1_000 and r.t_ns >= t0_ns
        _check_link_tokens(peer.alive, zid)
    finally:
        peer.close()


def _check_link_tokens(alive, zid):
    tokens = [parse_token(key) for key in alive]
    assert sorted(t.kind for t in tokens) == ["MP", "NN"]
    node = next(t for t in tokens if t.kind == "NN")
    pub = next(t for t in tokens if t.kind == "MP")
    assert (node.domain_id, node.zid, node.enclave, node.namespace) == (0, zid, "%", "%")
    assert node.node_name == "camservo"
    assert (pub.zid, pub.node_id, pub.node_name) == (zid, node.node_id, "camservo")
    assert pub.entity_id != node.node_id
    assert (pub.topic, pub.type_name) == ("/cmd_vel", "geometry_msgs::msg::dds_::TwistStamped_")
    assert (pub.type_hash, pub.depth, pub.enclave, pub.namespace) == (
        TWIST_STAMPED_HASH,
        10,
        "%",
        "%",
    )


def test_tokens_live_while_the_link_does():
    port = free_port()
    peer = RmwPeer(port, domain_id=7, topic="/robot1/cmd_vel", msg_type="Twist")
    try:
        link = rmw_link(port, key="robot1/cmd_vel", msg_type="Twist", ros_domain_id=7)
        try:
            assert wait_until(lambda: len(peer.live_tokens()) == 2)
            kinds = {t.kind: t for t in peer.live_tokens()}
            assert set(kinds) == {"NN", "MP"}
            assert (kinds["MP"].domain_id, kinds["MP"].topic) == (7, "/robot1/cmd_vel")
            assert kinds["MP"].type_name == "geometry_msgs::msg::dds_::Twist_"
            link.send(Twist(0.1, 0.0))
            got = peer.wait_for(lambda g: any(r.msg.linear.x == 0.1 for r in g))
            assert got[0].key.startswith("7/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/")
        finally:
            link.close()
        assert wait_until(lambda: peer.live_tokens() == [])
    finally:
        peer.close()


def test_reachable_follows_the_rmw_subscription():
    port = free_port()
    peer = RmwPeer(port)
    try:
        with rmw_link(port) as link:
            assert wait_until(lambda: link.reachable)
            peer.sub.undeclare()  # the robot's node goes away
            assert wait_until(lambda: not link.reachable)
    finally:
        peer.close()


def test_the_bridge_wire_sends_no_attachment_and_no_tokens():
    port = free_port()
    peer = RmwPeer(port)
    bridge_rx = peer.session.declare_subscriber("cmd_vel", lambda s: seen.append(s.attachment))
    seen = []
    try:
        zenoh_cfg = ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[])
        with ZenohRobotLink(ZenohLinkConfig(zenoh=zenoh_cfg, repeat_hz=20)) as link:
            assert wait_until(lambda: len(seen) >= 3)
            assert link.cfg.wire == "bridge"
        assert set(seen) == {None}
        assert peer.got == [] and peer.alive == {}
    finally:
        bridge_rx.undeclare()
        peer.close()

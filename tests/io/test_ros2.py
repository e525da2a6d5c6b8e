import pytest
from rosbags.typesys import Stores, get_typestore

from camservo.errors import CamservoError
from camservo.io.ros2 import cdr_to_twist, ros2_typestore, twist_to_cdr
from camservo.types import Twist

# Worked out by hand from the CDR rules: encapsulation 00 01 00 00 (little endian), then
# six float64 (aligned to 8 from the end of the header). 0.5 = 0x3FE0..., -0.25 = 0xBFD0...
TWIST_BYTES = bytes.fromhex(
    "00010000000000000000e03f" + "0000000000000000" * 4 + "000000000000d0bf"
)
# Header: sec int32 12, nanosec uint32 345, frame_id "base_link" as uint32 length 10 with
# its NUL, two bytes of padding to align the float64s, then the Twist as above.
TWIST_STAMPED_BYTES = bytes.fromhex(
    "00010000"
    "0c000000"
    "59010000"
    "0a000000"
    "626173655f6c696e6b00"
    "0000"
    "000000000000e03f" + "0000000000000000" * 4 + "000000000000d0bf"
)
# rosbags' own Jazzy typestore, not the library's: the decoding these tests trust.
JAZZY = get_typestore(Stores.ROS2_JAZZY)


def test_the_default_message_is_twist_stamped():
    assert twist_to_cdr(Twist(0.5, -0.25), t_s=12.000000345) == TWIST_STAMPED_BYTES
    assert cdr_to_twist(TWIST_STAMPED_BYTES) == Twist(0.5, -0.25)


def test_twist_bytes_are_ros2_cdr():
    got = twist_to_cdr(Twist(0.5, -0.25), "Twist")
    assert got == TWIST_BYTES
    msg = JAZZY.deserialize_cdr(got, "geometry_msgs/msg/Twist")
    assert (msg.linear.x, msg.linear.y, msg.linear.z) == (0.5, 0.0, 0.0)
    assert (msg.angular.x, msg.angular.y, msg.angular.z) == (0.0, 0.0, -0.25)


def test_twist_stamped_bytes_are_ros2_cdr():
    got = twist_to_cdr(Twist(0.5, -0.25), "TwistStamped", t_s=12.000000345)
    assert got == TWIST_STAMPED_BYTES
    msg = JAZZY.deserialize_cdr(got, "geometry_msgs/msg/TwistStamped")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert msg.header.frame_id == "base_link"
    assert (msg.twist.linear.x, msg.twist.angular.z) == (0.5, -0.25)


def test_twist_stamped_carries_another_frame_id():
    got = twist_to_cdr(Twist(0.1, 0.2), "TwistStamped", t_s=3.5, frame_id="robot1/base")
    msg = JAZZY.deserialize_cdr(got, "geometry_msgs/msg/TwistStamped")
    assert msg.header.frame_id == "robot1/base"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 500_000_000)


def test_the_typestore_is_jazzys():
    # REP-2011 hashes of the Jazzy definitions (as `ros2 interface` prints them there).
    store = ros2_typestore()
    assert store.hash_rihs01("geometry_msgs/msg/Twist").startswith("RIHS01_9c45bf16")
    assert store.hash_rihs01("geometry_msgs/msg/TwistStamped").startswith("RIHS01_5f0fcd4f")
    assert store.hash_rihs01("geometry_msgs/msg/TwistStamped") == JAZZY.hash_rihs01(
        "geometry_msgs/msg/TwistStamped"
    )


@pytest.mark.parametrize(
    ("payload", "kind"), [(TWIST_BYTES, "Twist"), (TWIST_STAMPED_BYTES, "TwistStamped")]
)
def test_decoding_known_bytes(payload, kind):
    assert cdr_to_twist(payload, kind) == Twist(0.5, -0.25)


@pytest.mark.parametrize(
    ("payload", "kind"), [(TWIST_BYTES, "TwistStamped"), (TWIST_STAMPED_BYTES, "Twist")]
)
def test_the_other_message_type_is_one_line_error(payload, kind):
    with pytest.raises(CamservoError, match=f"is not a {kind}:") as err:
        cdr_to_twist(payload, kind)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("kind", ["Twist", "TwistStamped"])
@pytest.mark.parametrize("payload", [b"", b"\x00\x01\x00\x00abc", b"garbage!" * 3])
def test_malformed_payloads_are_a_camservo_error(payload, kind):
    with pytest.raises(CamservoError, match=f"is not a {kind}") as err:
        cdr_to_twist(payload, kind)
    assert "\n" not in str(err.value)


def test_the_wire_modules_do_not_import_opencv():
    """The robot agent runs on a Raspberry Pi without OpenCV, torch or pybullet."""
    import subprocess
    import sys

    code = (
        "import sys, camservo.agent.agent, camservo.io.rmw_zenoh, camservo.io.zenoh_link\n"
        "print(sorted(m for m in ('cv2', 'torch', 'pybullet', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

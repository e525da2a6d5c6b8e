import pytest

from camservo.errors import CamservoError
from camservo.io.ros2 import cdr_to_twist, twist_to_cdr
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


def test_twist_bytes_are_ros2_cdr():
    assert twist_to_cdr(Twist(0.5, -0.25)) == TWIST_BYTES


def test_twist_stamped_bytes_are_ros2_cdr():
    got = twist_to_cdr(Twist(0.5, -0.25), "TwistStamped", t_s=12.000000345)
    assert got == TWIST_STAMPED_BYTES


@pytest.mark.parametrize(
    ("payload", "kind"), [(TWIST_BYTES, "Twist"), (TWIST_STAMPED_BYTES, "TwistStamped")]
)
def test_decoding_known_bytes(payload, kind):
    assert cdr_to_twist(payload, kind) == Twist(0.5, -0.25)


@pytest.mark.parametrize("payload", [b"", b"\x00\x01\x00\x00abc", b"garbage!" * 3])
def test_malformed_payloads_are_a_camservo_error(payload):
    with pytest.raises(CamservoError, match="is not a Twist"):
        cdr_to_twist(payload)

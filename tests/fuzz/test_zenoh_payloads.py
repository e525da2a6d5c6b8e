"""Fuzz what arrives on a cmd_vel key over Zenoh: any bytes, a Twist or TwistStamped with
its bytes damaged, or well-formed CDR carrying NaN, infinity or huge numbers; and on the
rmw_zenoh wire, a good command with no attachment, any bytes or a damaged one.

The decoding gives a finite Twist or refuses in one line; the robot agent and the
simulator's subscriber never raise from their callback (that would kill Zenoh's thread
for every later command), count what they drop, and drive only within their limits."""

from __future__ import annotations

import math
import struct
import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st

from camservo.agent.agent import AgentConfig, RobotAgent
from camservo.agent.drivers import Driver
from camservo.io.rmw_zenoh import Attachment
from camservo.io.ros2 import cdr_to_twist, twist_to_cdr
from camservo.sim.serve import ServeConfig, ServeStats, _Commands
from camservo.types import Twist
from fuzz.kit import SPECIAL_NUMBERS, damaged_bytes, fuzz, refused_or_done

MSG_TYPES = ["Twist", "TwistStamped"]
VALID = [
    twist_to_cdr(Twist(0.2, -0.5), "Twist"),
    twist_to_cdr(Twist(0.2, -0.5), "TwistStamped", t_s=12.5, frame_id="base_link"),
]
floats = st.sampled_from([x for x in SPECIAL_NUMBERS if isinstance(x, float)]) | st.floats()


def raw_twist(little: bool, values: list[float]) -> bytes:
    """A Twist's CDR by hand (encapsulation header, six float64s): any numbers at all."""
    order = "<" if little else ">"
    return (b"\x00\x01\x00\x00" if little else b"\x00\x00\x00\x00") + struct.pack(
        f"{order}6d", *values
    )


def stamped(twist: bytes, sec: int, nanosec: int, frame_id: bytes, declared: int) -> bytes:
    """A TwistStamped's CDR by hand: the header's string may say any length."""
    body = struct.pack("<iI", sec, nanosec) + struct.pack("<I", declared) + frame_id
    body += b"\x00" * (-len(body) % 8)
    return b"\x00\x01\x00\x00" + body + twist[4:]


payloads = st.one_of(
    st.binary(max_size=128),
    st.sampled_from(VALID).flatmap(damaged_bytes),
    st.builds(raw_twist, st.booleans(), st.lists(floats, min_size=6, max_size=6)),
    st.builds(
        stamped,
        st.builds(raw_twist, st.just(True), st.lists(floats, min_size=6, max_size=6)),
        st.integers(-(2**31), 2**31 - 1),
        st.integers(0, 2**32 - 1),
        st.binary(max_size=12),
        st.sampled_from([0, 1, 5, 2**31, 2**32 - 1]),
    ),
)


class Payload:
    def __init__(self, data: bytes):
        self.data = data

    def to_bytes(self) -> bytes:
        return self.data


class Sample:
    def __init__(self, data: bytes, attachment: bytes | None = None):
        self.payload = Payload(data)
        self.attachment = None if attachment is None else Payload(attachment)


class RecordingDriver(Driver):
    def __init__(self):
        self.applied: list[Twist] = []
        self.lock = threading.Lock()

    def apply(self, twist: Twist) -> None:
        with self.lock:
            self.applied.append(twist)


class FakeSession:
    """What the agent needs of a Zenoh session: a subscriber and liveliness tokens it can
    undeclare, and an id for the tokens."""

    class Declared:
        def undeclare(self):
            pass

    class Info:
        def zid(self):
            return "1f2e3d"

    info = Info()

    def declare_subscriber(self, key, callback):
        return self.Declared()

    def liveliness(self):
        return self

    def declare_token(self, key):
        return self.Declared()


@pytest.fixture(scope="module")
def agents():
    """A robot agent per wire and message type, on a fake session (samples are handed in)."""
    made = {}
    for wire in ("bridge", "rmw_zenoh"):
        for msg_type in MSG_TYPES:
            cfg = AgentConfig(msg_type=msg_type, wire=wire, timeout_s=10.0)
            made[wire, msg_type] = RobotAgent(cfg, RecordingDriver(), session=FakeSession())
    yield made
    for agent in made.values():
        agent.close()


def taken_or_counted(agent: RobotAgent, sample: Sample) -> bool:
    """Hand the sample to the agent: whether it drove; it must drive or count a drop."""
    before = (agent.stats.received, agent.stats.malformed, len(agent.driver.applied))
    agent._on_sample(sample)
    after = (agent.stats.received, agent.stats.malformed, len(agent.driver.applied))
    assert sum(after[:2]) == sum(before[:2]) + 1  # taken or counted as malformed
    assert after[2] - before[2] == after[0] - before[0]
    for applied in agent.driver.applied[before[2] :]:
        assert abs(applied.v_mps) <= agent.cfg.max_v_mps
        assert abs(applied.omega_radps) <= agent.cfg.max_omega_radps
    return after[0] > before[0]


@fuzz(250)
@given(payload=payloads, msg_type=st.sampled_from(MSG_TYPES))
def test_a_cmd_vel_payload_is_a_finite_twist_or_dropped_and_counted(agents, payload, msg_type):
    twist = refused_or_done(cdr_to_twist, payload, msg_type)
    if twist is not None:
        assert math.isfinite(twist.v_mps) and math.isfinite(twist.omega_radps)

    assert taken_or_counted(agents["bridge", msg_type], Sample(payload)) == (twist is not None)

    stats = ServeStats()
    commands = _Commands(ServeConfig(msg_type=msg_type), stats)
    commands.on_sample(Sample(payload))
    assert stats.commands + stats.malformed == 1
    pending, _ = commands.take()
    assert (pending is None) == (twist is None)


GOOD_ATTACHMENT = Attachment(7, 1_765_000_000_000_000_000, bytes(range(16))).to_bytes()
attachments = st.one_of(
    st.none(),
    st.binary(max_size=48),
    st.just(GOOD_ATTACHMENT),
    damaged_bytes(GOOD_ATTACHMENT),
)


def well_formed(attachment: bytes | None) -> bool:
    """The layout by hand: two int64s (any 16 bytes are), the GID's length 16, the GID."""
    return attachment is not None and len(attachment) == 33 and attachment[16] == 16


@fuzz(200)
@given(attachment=attachments, msg_type=st.sampled_from(MSG_TYPES))
def test_an_rmw_zenoh_command_is_taken_only_with_a_well_formed_attachment(
    agents, attachment, msg_type
):
    sample = Sample(VALID[MSG_TYPES.index(msg_type)], attachment)
    assert taken_or_counted(agents["rmw_zenoh", msg_type], sample) == well_formed(attachment)

    stats = ServeStats()
    commands = _Commands(ServeConfig(msg_type=msg_type, wire="rmw_zenoh"), stats)
    commands.on_sample(sample)
    assert (stats.commands, stats.malformed) == ((1, 0) if well_formed(attachment) else (0, 1))

"""Fuzz what arrives on a cmd_vel key over Zenoh: any bytes, a Twist or TwistStamped with
its bytes damaged, or well-formed CDR carrying NaN, infinity or huge numbers.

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
from camservo.io.ros2 import cdr_to_twist, twist_to_cdr
from camservo.sim.serve import ServeStats, _Commands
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
    def __init__(self, data: bytes):
        self.payload = Payload(data)


class RecordingDriver(Driver):
    def __init__(self):
        self.applied: list[Twist] = []
        self.lock = threading.Lock()

    def apply(self, twist: Twist) -> None:
        with self.lock:
            self.applied.append(twist)


class FakeSession:
    """What the agent needs of a Zenoh session: a subscriber it can undeclare."""

    class Subscriber:
        def undeclare(self):
            pass

    def declare_subscriber(self, key, callback):
        return self.Subscriber()


@pytest.fixture(scope="module")
def agents():
    """A robot agent per message type, on a fake session (samples are handed in)."""
    made = {}
    for msg_type in MSG_TYPES:
        cfg = AgentConfig(msg_type=msg_type, timeout_s=10.0)
        made[msg_type] = RobotAgent(cfg, RecordingDriver(), session=FakeSession())
    yield made
    for agent in made.values():
        agent.close()


@fuzz(250)
@given(payload=payloads, msg_type=st.sampled_from(MSG_TYPES))
def test_a_cmd_vel_payload_is_a_finite_twist_or_dropped_and_counted(agents, payload, msg_type):
    twist = refused_or_done(cdr_to_twist, payload, msg_type)
    if twist is not None:
        assert math.isfinite(twist.v_mps) and math.isfinite(twist.omega_radps)

    agent = agents[msg_type]
    before = (agent.stats.received, agent.stats.malformed, len(agent.driver.applied))
    agent._on_sample(Sample(payload))
    after = (agent.stats.received, agent.stats.malformed, len(agent.driver.applied))
    assert sum(after[:2]) == sum(before[:2]) + 1  # taken or counted as malformed
    assert after[2] - before[2] == after[0] - before[0]
    for applied in agent.driver.applied[before[2] :]:
        assert abs(applied.v_mps) <= agent.cfg.max_v_mps
        assert abs(applied.omega_radps) <= agent.cfg.max_omega_radps

    stats = ServeStats()
    commands = _Commands(msg_type, stats)
    commands.on_sample(Sample(payload))
    assert stats.commands + stats.malformed == 1
    pending, _ = commands.take()
    assert (pending is None) == (twist is None)

"""A stand-in for an rmw_zenoh_cpp subscription on cmd_vel, written for the tests from
rmw_zenoh's docs/design.md (Jazzy 0.2.5+, Kilted), independent of camservo's own code:

- data key `<domain_id>/<topic without its leading '/'>/<DDS type>/<RIHS01 hash>`;
- attachment, 33 bytes: int64 LE sequence number, int64 LE timestamp (ns), one byte with
  the GID's length (16), the 16-byte GID;
- liveliness tokens `@ros2_lv/<domain>/<zid>/<nid>/<id>/<kind>/<enclave>/<namespace>/
  <node>` and, for MP/MS, `/<mangled topic>/<type>/<hash>/<qos>`.

It parses every byte itself (struct, rosbags), so a mistake in the library's encoding
cannot hide behind the same mistake in its decoding.
"""

from __future__ import annotations

import json
import re
import struct
import threading
import time
from dataclasses import dataclass

import zenoh
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
HEX = re.compile(r"[0-9a-f]+")
HASH = re.compile(r"RIHS01_[0-9a-f]{64}")


def rmw_key(domain_id: int, topic: str, msg_type: str) -> str:
    msgtype = f"geometry_msgs/msg/{msg_type}"
    dds_type = f"geometry_msgs::msg::dds_::{msg_type}_"
    return f"{domain_id}/{topic.removeprefix('/')}/{dds_type}/{JAZZY.hash_rihs01(msgtype)}"


def parse_attachment(raw: bytes) -> tuple[int, int, bytes]:
    """(sequence number, timestamp ns, GID), byte by byte per the design doc's layout."""
    assert len(raw) == 33, f"attachment of {len(raw)} bytes: {raw.hex()}"
    sequence_number, t_ns = struct.unpack_from("<qq", raw, 0)
    assert raw[16] == 16, f"GID length byte {raw[16]}"
    return sequence_number, t_ns, raw[17:33]


@dataclass(frozen=True)
class Token:
    domain_id: int
    zid: str
    node_id: int
    entity_id: int
    kind: str
    enclave: str
    namespace: str
    node_name: str
    topic: str | None = None
    type_name: str | None = None
    type_hash: str | None = None
    depth: int | None = None


def parse_qos(qos: str) -> int:
    """The depth in a QoS chunk whose other parts are all rmw_zenoh's defaults (empty)."""
    reliability, durability, history, deadline, lifespan, liveliness = qos.split(":")
    kind, depth = history.split(",")
    assert (reliability, durability, kind) == ("", "", ""), qos
    assert (deadline, lifespan, liveliness) == (",", ",", ",,"), qos
    return int(depth)


def parse_token(key: str) -> Token:
    chunks = key.split("/")
    assert chunks[0] == "@ros2_lv", key
    kind = chunks[5]
    assert len(chunks) == (9 if kind == "NN" else 13), key
    assert HEX.fullmatch(chunks[2]), key
    assert chunks[3].isdigit() and chunks[4].isdigit(), key
    base = dict(
        domain_id=int(chunks[1]),
        zid=chunks[2],
        node_id=int(chunks[3]),
        entity_id=int(chunks[4]),
        kind=kind,
        enclave=chunks[6],
        namespace=chunks[7],
        node_name=chunks[8],
    )
    if kind == "NN":
        assert chunks[3] == chunks[4], "a node's token repeats its id"
        return Token(**base)
    assert kind in ("MP", "MS", "SS", "SC"), key
    assert HASH.fullmatch(chunks[11]), key
    return Token(
        **base,
        topic=chunks[9].replace("%", "/"),
        type_name=chunks[10],
        type_hash=chunks[11],
        depth=parse_qos(chunks[12]),
    )


@dataclass(frozen=True)
class Received:
    key: str
    sequence_number: int
    t_ns: int
    gid: bytes
    msg: object


class RmwPeer:
    """Listens on 127.0.0.1:port (or connects there); subscribes to one topic's rmw_zenoh
    key and watches the domain's liveliness tokens."""

    def __init__(
        self, port: int, domain_id=0, topic="/cmd_vel", msg_type="TwistStamped", connect=False
    ):
        conf = zenoh.Config()
        endpoint = json.dumps([f"tcp/127.0.0.1:{port}"])
        conf.insert_json5("connect/endpoints" if connect else "listen/endpoints", endpoint)
        if connect:  # a client: through a router it gets what the router routes to it
            conf.insert_json5("mode", '"client"')
            conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.msg_type = f"geometry_msgs/msg/{msg_type}"
        self.key = rmw_key(domain_id, topic, msg_type)
        self.lock = threading.Lock()
        self.got: list[Received] = []
        self.without_attachment = 0
        self.alive: dict[str, bool] = {}
        self.sub = self.session.declare_subscriber(self.key, self._on_sample)
        self.tokens = self.session.liveliness().declare_subscriber(
            f"@ros2_lv/{domain_id}/**", self._on_token, history=True
        )

    def _on_sample(self, sample):
        if sample.attachment is None:
            with self.lock:
                self.without_attachment += 1
            return
        seq, t_ns, gid = parse_attachment(sample.attachment.to_bytes())
        msg = JAZZY.deserialize_cdr(sample.payload.to_bytes(), self.msg_type)
        with self.lock:
            self.got.append(Received(str(sample.key_expr), seq, t_ns, gid, msg))

    def _on_token(self, sample):
        with self.lock:
            self.alive[str(sample.key_expr)] = sample.kind == zenoh.SampleKind.PUT

    def live_tokens(self) -> list[Token]:
        with self.lock:
            return [parse_token(key) for key, alive in self.alive.items() if alive]

    def wait_for(self, predicate, timeout_s=3.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                got = list(self.got)
            if predicate(got):
                return got
            time.sleep(0.02)
        raise AssertionError(f"not seen in {timeout_s} s: {self.got[-3:]}")

    def close(self):
        self.session.close()


class RmwCommandPeer(RmwPeer):
    """The robot side of a benchmark run: RmwPeer connected to `where`, each sample checked
    (a sample it cannot parse is refused, not lost in Zenoh's callback thread)."""

    def __init__(self, where: str, msg_type: str = "TwistStamped", topic: str = "/cmd_vel"):
        self.topic, self.refused = topic, []
        self.publishers: dict[str, Token] = {}
        port = int(where.rsplit(":", 1)[1])
        super().__init__(port, 0, topic, msg_type, connect=True)

    def _on_sample(self, sample):
        try:
            super()._on_sample(sample)
        except Exception as err:  # an AssertionError of the parsers, or rosbags' own
            with self.lock:
                self.refused.append(f"{type(err).__name__}: {err}")

    def _on_token(self, sample):
        super()._on_token(sample)
        try:
            token = parse_token(str(sample.key_expr))
        except AssertionError as err:
            with self.lock:
                self.refused.append(f"token {sample.key_expr}: {err}")
            return
        if token.kind == "MP" and token.topic == self.topic:
            with self.lock:
                self.publishers[str(sample.key_expr)] = token

    def summary(self) -> dict:
        with self.lock:
            got, refused = list(self.got), list(self.refused)
            publishers = dict(self.publishers)
            still_alive = [k for k in publishers if self.alive.get(k)]
        seqs = [r.sequence_number for r in got]
        stamps_ok = all(abs(r.t_ns * 1e-9 - _stamp_s(r.msg)) < 1.0 for r in got)
        driving = sum(1 for r in got if _twist(r.msg) != (0.0, 0.0))
        ends_stopped = bool(got) and _twist(got[-1].msg) == (0.0, 0.0)
        wanted_hash = self.key.rsplit("/", 1)[1]
        typed = [t for t in publishers.values() if t.type_hash == wanted_hash]
        checks = {
            "sequence_numbers_count_up_by_1": seqs == list(range(seqs[0], seqs[0] + len(seqs)))
            if seqs
            else False,
            "one_gid": len({r.gid for r in got}) == 1,
            "attachment_stamp_matches_header": stamps_ok,
            "publisher_token_seen": bool(typed),
            "publisher_token_gone_after": bool(typed) and not still_alive,
            "every_sample_has_an_attachment": self.without_attachment == 0,
            "none_refused": not refused,
        }
        return {
            "style": "rmw_zenoh subscription",
            "key": self.key,
            "received": len(got),
            "driving": driving,
            "ends_stopped": ends_stopped,
            "refused": len(refused),
            "first_refusal": refused[0] if refused else None,
            "publisher_tokens": sorted(publishers),
            "checks": checks,
            "ok": driving > 0 and ends_stopped and all(checks.values()),
        }


def _twist(msg) -> tuple[float, float]:
    twist = getattr(msg, "twist", msg)
    return float(twist.linear.x), float(twist.angular.z)


def _stamp_s(msg) -> float:
    header = getattr(msg, "header", None)
    return time.time() if header is None else header.stamp.sec + header.stamp.nanosec * 1e-9

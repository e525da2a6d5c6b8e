"""ROS 2's own Zenoh middleware, rmw_zenoh_cpp, on the wire: its key, attachment and tokens.

A ROS 2 node using `RMW_IMPLEMENTATION=rmw_zenoh_cpp` takes commands from this side with
no bridge when they come as its publishers send them. Followed: rmw_zenoh_cpp as released
for Jazzy from 0.2.5 (June 2025, the first Jazzy binaries with ros2/rmw_zenoh#605, the
backport of #601 "Change serialization format in attachment_helpers.cpp") and for Kilted
(0.6.x), built on Zenoh 1.x; the layout as its docs/design.md (2025) gives it:

- "Topic and Service name mapping to Zenoh key expressions": the data key is
  `<domain_id>/<fully qualified name>/<type name>/<type hash>`, the name without its
  leading '/', the type as DDS names it (`geometry_msgs::msg::dds_::TwistStamped_`), the
  hash REP-2011's RIHS01 (rosbags computes it from the Jazzy definitions).
- "Publishers": every sample has an attachment of 33 bytes, written with Zenoh's own
  serializer: the sequence number (int64, little-endian; a publisher counts from 1), the
  source timestamp (int64 ns since the UNIX epoch) and the publisher's GID, 16 bytes
  after a 1-byte length (zenoh-cpp serialises the GID's std::array as a sequence, which
  is what zenoh.ext.z_serialize makes of Python bytes). Releases before that change
  (Jazzy 0.2.3 and older) put the field names as strings in front of each field; those
  are not read here. A subscription drops a sample without a well-formed attachment.
- "Graph Cache", "Nodes", "Publishers", "Subscriptions": liveliness tokens
  `@ros2_lv/<domain_id>/<zid>/<node_id>/<node_id>/NN/<enclave>/<namespace>/<node name>`
  for a node, and for its publisher (MP) or subscription (MS)
  `@ros2_lv/<domain_id>/<zid>/<node_id>/<entity_id>/<kind>/<enclave>/<namespace>/
  <node name>/<topic>/<type name>/<type hash>/<qos>`, where enclave, namespace and topic
  are mangled (each '/' becomes '%'; an empty or root name is just '%'), the zid is the
  session's Zenoh id as Zenoh prints it, and the ids count up within one context.
- "Quality of Service" and liveliness_utils.cpp's qos_to_keyexpr: the QoS chunk is
  `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:
  <liveliness>,<lease s>,<ns>`, each part empty where it is rmw_zenoh's default
  (reliable, volatile, keep-last, depth 42, infinite durations, automatic liveliness).

The GID is any 16 bytes unique to the publisher and constant over its life; subscribers
only carry it along. rmw_zenoh_cpp makes its own from an XXH3-128 hash of the publisher's
token; here it is a BLAKE2b-128 hash of that token (the standard library has no XXH3).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import re
import threading
from dataclasses import dataclass
from typing import Literal

import zenoh
from zenoh.ext import Int64, ZDeserializeError, z_deserialize, z_serialize

from camservo.errors import CamservoError
from camservo.io.ros2 import MSGTYPES, TwistType, ros2_typestore

ADMIN_SPACE = "@ros2_lv"
GID_BYTES = 16
ATTACHMENT_BYTES = 8 + 8 + 1 + GID_BYTES
# A cmd_vel publisher's or subscription's QoS as rclcpp makes it by default (reliable,
# volatile, keep the last 10): only the depth differs from rmw_zenoh's defaults.
CMD_VEL_QOS = "::,10:,:,:,,"
EntityKind = Literal["MP", "MS"]

_ROS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def ros_topic_problem(key: str) -> str | None:
    """Why key is not a ROS 2 topic name (without its leading '/'), or None if it is."""
    for token in key.split("/"):
        if not _ROS_TOKEN.fullmatch(token) or "__" in token:
            return (
                f"{key!r} is not a ROS 2 topic name: each part between '/' must be letters, "
                "digits and single underscores, not starting with a digit"
            )
    return None


def mangle(name: str) -> str:
    """A name as one key chunk: each '/' is '%', and an empty name is '%'."""
    return name.replace("/", "%") or "%"


@dataclass(frozen=True)
class RmwTopic:
    """One topic as rmw_zenoh names it: key is the ROS topic without its leading '/'."""

    key: str
    msg_type: TwistType
    domain_id: int = 0

    @property
    def name(self) -> str:
        return "/" + self.key

    @property
    def dds_type(self) -> str:
        package, kind, name = MSGTYPES[self.msg_type].split("/")
        return f"{package}::{kind}::dds_::{name}_"

    @property
    def type_hash(self) -> str:
        return ros2_typestore().hash_rihs01(MSGTYPES[self.msg_type])

    @property
    def data_key(self) -> str:
        return f"{self.domain_id}/{self.key}/{self.dds_type}/{self.type_hash}"


def node_token(domain_id: int, zid: str, node_id: int, node_name: str) -> str:
    """A node's liveliness token; namespace and enclave are the root, '/'."""
    chunks = [ADMIN_SPACE, str(domain_id), zid, str(node_id), str(node_id), "NN"]
    return "/".join([*chunks, mangle("/"), mangle("/"), node_name])


def entity_token(
    topic: RmwTopic, zid: str, node_id: int, entity_id: int, kind: EntityKind, node_name: str
) -> str:
    """A publisher's (MP) or subscription's (MS) liveliness token, in a root-namespace node."""
    chunks = [ADMIN_SPACE, str(topic.domain_id), zid, str(node_id), str(entity_id), kind]
    chunks += [mangle("/"), mangle("/"), node_name, mangle(topic.name)]
    return "/".join([*chunks, topic.dds_type, topic.type_hash, CMD_VEL_QOS])


def gid_of(token: str) -> bytes:
    return hashlib.blake2b(token.encode(), digest_size=GID_BYTES).digest()


@dataclass(frozen=True)
class Attachment:
    sequence_number: int
    source_timestamp_ns: int
    source_gid: bytes

    def to_bytes(self) -> bytes:
        fields = (Int64(self.sequence_number), Int64(self.source_timestamp_ns), self.source_gid)
        return z_serialize(fields).to_bytes()

    @classmethod
    def from_bytes(cls, raw: bytes) -> Attachment:
        """The attachment in raw; CamservoError for anything but the 33-byte layout."""
        if len(raw) != ATTACHMENT_BYTES:
            raise CamservoError(
                f"rmw_zenoh attachment of {len(raw)} bytes: expected {ATTACHMENT_BYTES} "
                "(sequence number, timestamp, 16-byte GID)"
            )
        try:
            seq, t_ns, gid = z_deserialize(tuple[Int64, Int64, bytes], zenoh.ZBytes(raw))
        except ZDeserializeError as err:
            raise CamservoError(f"rmw_zenoh attachment does not parse: {err}") from err
        if len(gid) != GID_BYTES:
            raise CamservoError(f"rmw_zenoh attachment has a {len(gid)}-byte GID, not 16")
        return cls(int(seq), int(t_ns), bytes(gid))


def sample_attachment(sample: zenoh.Sample) -> Attachment:
    """The sample's attachment; CamservoError if it has none or a malformed one."""
    if sample.attachment is None:
        raise CamservoError("sample on an rmw_zenoh key without an attachment")
    return Attachment.from_bytes(sample.attachment.to_bytes())


# One id counter for the process, so that nodes and entities sharing a session (one
# rmw_zenoh context) never share an id, as rmw_zenoh_cpp counts them within a context.
_entity_ids = itertools.count()


class RmwEndpoint:
    """A node with one publisher or subscription, as rmw_zenoh's graph sees it: their
    liveliness tokens, declared from construction to `undeclare`, and a publisher's
    attachments."""

    def __init__(
        self, session: zenoh.Session, topic: RmwTopic, kind: EntityKind, node_name: str
    ) -> None:
        self.topic = topic
        zid = str(session.info.zid())
        node_id, entity_id = next(_entity_ids), next(_entity_ids)
        self.node_token = node_token(topic.domain_id, zid, node_id, node_name)
        self.entity_token = entity_token(topic, zid, node_id, entity_id, kind, node_name)
        self.gid = gid_of(self.entity_token)
        self._lock = threading.Lock()
        self._sequence_number = 1
        liveliness = session.liveliness()
        self._tokens = [liveliness.declare_token(self.node_token)]
        try:
            self._tokens.append(liveliness.declare_token(self.entity_token))
        except BaseException:
            self.undeclare()
            raise

    def next_attachment(self, t_ns: int) -> bytes:
        """The attachment for the next sample this publisher sends, stamped t_ns."""
        with self._lock:
            seq, self._sequence_number = self._sequence_number, self._sequence_number + 1
        return Attachment(seq, t_ns, self.gid).to_bytes()

    def undeclare(self) -> None:
        while self._tokens:
            token = self._tokens.pop()
            # A closed session has taken its tokens with it already.
            with contextlib.suppress(zenoh.ZError):
                token.undeclare()

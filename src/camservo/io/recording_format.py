"""The on-disk format of a session recording: topics, message types and their conversions.

A recording is a rosbag2 bag in MCAP storage, so Foxglove and `ros2 bag` open it as is.

Stamps (format version 2): every message's log time and header stamp is wall-clock ROS
time, ns since 1970, so a recording lines up with the robot's own bags. The loops stamp
frames and commands on their camera's clock (monotonic on real runs, sim time in the
simulator); the Recorder maps that clock to the wall clock with one offset taken when
the recording starts (wall now minus the camera clock now), so stamps stay as monotonic
as the camera's: a real run's frames get their capture time on the wall clock, a
simulated run's get its sim time plus the wall-clock time the recording started, less
the sim time then (0 for a fresh simulator). The offset (CLOCK_OFFSET_KEY, integer ns)
is in metadata.yaml's custom_data and, for a recording killed before metadata.yaml is
written, in an MCAP metadata record (CLOCK_METADATA_NAME) right after the file header.
Readers subtract it: `Recording` gives times on the camera's clock, as the loops saw
them. A version 1 recording (no offset) was stamped on the camera clock: offset 0.

Topics (TOPIC_MSGTYPES): the frames (CompressedImage); /cmd_vel, the command the loop
sent for each frame (TwistStamped); /cmd_vel_published, every command the robot link
actually put on the wire, the link's 10 Hz repeats, watchdog zeros and stops included
(TwistStamped, stamped as the wire message was), with its reason on
/cmd_vel_published/reason (std_msgs/String "send", "repeat", "watchdog" or "stop", one
per command at the same log time: no standard message carries a twist with a reason);
the robot's box, heading, geofence and path as foxglove_msgs/ImageAnnotations and
vision_msgs/Detection2DArray (camservo.io.annotations), which Foxglove draws over the
image. Two custom types remain, where no standard one fits: camservo_msgs/SimTruth (the
simulator's ground truth: pose, image heading, true box, visible fraction) and
camservo_msgs/RobotDetection (the pipeline's box and score, or "not found", one per frame;
the labelling steps read it back; Detection2DArray says the same for viewers).

A run of several robots records each robot's commands and detection under its name's
namespace (ROBOT_TOPICS: /robot2/cmd_vel, /robot2/cmd_vel_published and its reason,
/robot2/camservo/detection), and every robot's box with its name in each frame's one
ImageAnnotations and Detection2DArray (a Detection2D's id is the robot's name).

Each frame's JPEG carries its own checksum: a comment segment (which every decoder skips)
with the CRC-32 and length of the JPEG's other bytes. MCAP as rosbags writes it has no
checksum, and a JPEG with flipped bytes still decodes, to a wrong picture, with no more
than libjpeg's "Corrupt JPEG data" on stderr. Recordings made before the checksum are
read as before: only a frame that does not decode at all is found unreadable.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import re
import tokenize
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.records import Metadata as McapMetadata
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from camservo.config import ROBOT_NAME
from camservo.errors import CamservoError
from camservo.io.annotations import (
    ANNOTATIONS_MSGTYPE,
    ANNOTATIONS_TOPIC,
    DETECTIONS_MSGTYPE,
    DETECTIONS_TOPIC,
    register_annotation_types,
)
from camservo.truth import GroundTruth
from camservo.types import Box, Frame, Twist

IMAGE_TOPIC = "/camera/image/compressed"
CMD_VEL_TOPIC = "/cmd_vel"
TRUTH_TOPIC = "/sim/truth"
DETECTION_TOPIC = "/camservo/detection"
PUBLISHED_TOPIC = "/cmd_vel_published"
PUBLISHED_REASON_TOPIC = "/cmd_vel_published/reason"

IMAGE_MSGTYPE = "sensor_msgs/msg/CompressedImage"
CMD_VEL_MSGTYPE = "geometry_msgs/msg/TwistStamped"
TRUTH_MSGTYPE = "camservo_msgs/msg/SimTruth"
DETECTION_MSGTYPE = "camservo_msgs/msg/RobotDetection"
REASON_MSGTYPE = "std_msgs/msg/String"

TOPIC_MSGTYPES: dict[str, str] = {
    IMAGE_TOPIC: IMAGE_MSGTYPE,
    CMD_VEL_TOPIC: CMD_VEL_MSGTYPE,
    TRUTH_TOPIC: TRUTH_MSGTYPE,
    DETECTION_TOPIC: DETECTION_MSGTYPE,
    PUBLISHED_TOPIC: CMD_VEL_MSGTYPE,
    PUBLISHED_REASON_TOPIC: REASON_MSGTYPE,
    ANNOTATIONS_TOPIC: ANNOTATIONS_MSGTYPE,
    DETECTIONS_TOPIC: DETECTIONS_MSGTYPE,
}
PUBLISH_REASONS = ("send", "repeat", "watchdog", "stop")

IMAGE_FRAME_ID = "camera"
CMD_VEL_FRAME_ID = "base_link"
TRUTH_FRAME_ID = "world"
IMAGE_FORMAT = "jpeg"

METADATA_FILENAME = "metadata.yaml"
FRAME_INDEX_FILENAME = "frame_index.npy"
"""Sidecar with the image messages' bag timestamps (int64 ns, sorted), written on close."""

BAG_VERSION = 8
"""Metadata version 8, not rosbags' latest 9: version 9 writes offered_qos_profiles as a
YAML list, which rosbag2 before Jazzy (Humble, Iron) reads as a string and rejects."""
FORMAT_KEY = "camservo.recording_format"
FORMAT_VERSION = "2"
"""2: stamps are wall-clock ROS time, the clock offset in custom_data; 1: camera clock."""
CLOCK_OFFSET_KEY = "camservo.clock_offset_ns"
CLOCK_METADATA_NAME = "camservo.clock"

SIM_TRUTH_MSGDEF = """\
std_msgs/Header header
uint64 frame_index
float64 x_m
float64 y_m
float64 yaw_rad
float64 phi_image_rad
bool box_valid
float64[4] box_xyxy_px
float64 visible_fraction
"""

ROBOT_DETECTION_MSGDEF = """\
std_msgs/Header header
bool detected
float64[4] box_xyxy_px
float64 score
"""

_NS_PER_S = 1_000_000_000


@functools.cache
def camservo_typestore() -> Typestore:
    """The ROS 2 Humble typestore with camservo's own message types registered."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(SIM_TRUTH_MSGDEF, TRUTH_MSGTYPE))
    store.register(get_types_from_msg(ROBOT_DETECTION_MSGDEF, DETECTION_MSGTYPE))
    return register_annotation_types(store)


def t_s_to_ns(t_s: float, offset_ns: int = 0) -> int:
    """A time on the camera's clock as bag nanoseconds (wall clock: plus offset_ns);
    MCAP stores them unsigned."""
    if not math.isfinite(t_s) or t_s < 0.0:
        raise CamservoError(f"recording times must be finite and >= 0 s, got {t_s!r}")
    return round(float(t_s) * 1e9) + offset_ns


def ns_to_t_s(t_ns: int, offset_ns: int = 0) -> float:
    """Bag nanoseconds as a time on the camera's clock (offset_ns: the recording's)."""
    return (t_ns - offset_ns) / 1e9


def new_bag_writer(path: Path, clock_offset_ns: int = 0) -> Writer:
    """An opened rosbags Writer for an MCAP bag at path, its clock offset in custom_data."""
    writer = Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data(FORMAT_KEY, FORMAT_VERSION)
    writer.set_custom_data(CLOCK_OFFSET_KEY, str(int(clock_offset_ns)))
    writer.open()
    return writer


def mcap_storage(writer: Writer) -> McapWriter:
    """The MCAP storage inside a rosbags Writer, checked for the internals we rely on.

    rosbags buffers a chunk in memory and has no public flush, so kill-safety needs its
    McapWriter's close_chunk() and bio (checked against rosbags 0.11.9). Raise loudly if an
    upgrade moved them rather than silently losing the kill-safety.
    """
    storage = getattr(writer, "storage", None)
    ok = (
        isinstance(storage, McapWriter)
        and callable(getattr(storage, "close_chunk", None))
        and callable(getattr(getattr(storage, "bio", None), "flush", None))
    )
    if not ok:
        raise AssertionError(
            "rosbags internals changed: Writer.storage is no longer an McapWriter with "
            "close_chunk() and bio; camservo.io.recording cannot flush for kill-safety"
        )
    assert isinstance(storage, McapWriter)
    return storage


def custom_data(reader: Reader) -> dict[str, str] | None:
    """metadata.yaml's custom_data, which rosbags 0.11.9 reads into its directory reader's
    metadata and has no public accessor for; loud if an upgrade moved it."""
    metadata = getattr(getattr(reader, "storage", None), "metadata", None)
    if not hasattr(metadata, "custom"):
        raise AssertionError("rosbags internals changed: Reader.storage.metadata.custom is gone")
    return metadata.custom


def clock_metadata_record(clock_offset_ns: int) -> bytes:
    """The MCAP metadata record that keeps the clock offset in a killed recording."""
    builder = RecordBuilder()
    McapMetadata(CLOCK_METADATA_NAME, {CLOCK_OFFSET_KEY: str(int(clock_offset_ns))}).write(builder)
    return bytes(builder.end())


def clock_offset_from(custom: dict[str, str] | None) -> int:
    """The clock offset in a bag's custom data; 0 for a version 1 recording (none)."""
    text = (custom or {}).get(CLOCK_OFFSET_KEY)
    if text is None:
        return 0
    try:
        return int(text)
    except ValueError:
        raise CamservoError(f"{CLOCK_OFFSET_KEY} is not an integer: {text!r}") from None


ROBOT_TOPICS = (CMD_VEL_TOPIC, DETECTION_TOPIC, PUBLISHED_TOPIC, PUBLISHED_REASON_TOPIC)


def robot_topic(topic: str, robot: str | None) -> str:
    """A topic of one robot of several, under its name (/robot2/cmd_vel); robot None:
    the topic itself (one robot)."""
    return topic if robot is None else f"/{robot}{topic}"


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


@contextlib.contextmanager
def one_line_errors(path: Path, doing: str) -> Iterator[None]:
    """Re-raise anything the libraries raise as a one-line CamservoError naming path."""
    try:
        yield
    except CamservoError as exc:
        if str(exc).startswith(f"{path}: "):
            raise
        raise CamservoError(f"{path}: {_one_line(exc)}") from exc
    except Exception as exc:
        raise CamservoError(f"{path}: {doing} ({_one_line(exc)})") from exc


def topic_msgtype(topic: str) -> str | None:
    """The message type of a recording's topic, one robot's of several too; None: not
    a camservo topic."""
    if topic in TOPIC_MSGTYPES:
        return TOPIC_MSGTYPES[topic]
    name, _, rest = topic.removeprefix("/").partition("/")
    own = f"/{rest}"
    return TOPIC_MSGTYPES[own] if own in ROBOT_TOPICS and re.fullmatch(ROBOT_NAME, name) else None


def add_standard_connections(writer: Writer, robots: tuple[str, ...] = ()) -> dict[str, Connection]:
    """The standard topics, and ROBOT_TOPICS under each of several robots' names."""
    store = camservo_typestore()
    topics = dict(TOPIC_MSGTYPES)
    topics |= {robot_topic(t, r): TOPIC_MSGTYPES[t] for r in robots for t in ROBOT_TOPICS}
    return {
        topic: writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype in topics.items()
    }


def _header(t_ns: int, frame_id: str) -> Any:
    types = camservo_typestore().types
    stamp = types["builtin_interfaces/msg/Time"](sec=t_ns // _NS_PER_S, nanosec=t_ns % _NS_PER_S)
    return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * _NS_PER_S + int(header.stamp.nanosec)


def _serialize(msg: object, msgtype: str) -> bytes:
    return bytes(camservo_typestore().serialize_cdr(msg, msgtype))


def _deserialize(raw: bytes, msgtype: str) -> Any:
    return camservo_typestore().deserialize_cdr(raw, msgtype)


def encode_jpeg(image_bgr: np.ndarray, jpeg_quality: int) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    if not ok:
        raise CamservoError(f"could not JPEG-encode an image of shape {image_bgr.shape}")
    return np.asarray(buf, dtype=np.uint8).reshape(-1)


class UnreadableFrameError(CamservoError):
    """A recorded frame whose bytes were damaged (it fails its checksum or does not
    decode); the recording's other frames can still be read: skip it."""


_CHECK = re.compile(rb"\xff\xfe..camservo crc32=([0-9a-f]{8}) length=([0-9]+)", re.DOTALL)
_CHECK_WITHIN = 128  # the comment ends about 60 bytes in: after SOI and the JFIF header


def with_checksum(jpeg: np.ndarray) -> np.ndarray:
    """The JPEG with a comment segment, after its JFIF header, holding the CRC-32 and
    length of all its other bytes."""
    data = jpeg.tobytes()
    at = 2  # after SOI
    if data[2:4] == b"\xff\xe0":  # JFIF's APP0 stays first, as its standard wants
        at = 4 + int.from_bytes(data[4:6], "big")
    head, tail = data[:at], data[at:]
    crc = zlib.crc32(tail, zlib.crc32(head))
    text = b"camservo crc32=%08x length=%d" % (crc, len(head) + len(tail))
    comment = b"\xff\xfe" + (len(text) + 2).to_bytes(2, "big") + text
    return np.frombuffer(head + comment + tail, dtype=np.uint8)


def checked_jpeg(data: np.ndarray) -> np.ndarray:
    """The JPEG's bytes; UnreadableFrameError when its checksum comment does not match them."""
    buf = data.tobytes()
    found = _CHECK.search(buf, 0, _CHECK_WITHIN)
    if found is None:
        return data  # recorded before frames carried a checksum
    rest = buf[: found.start()] + buf[found.end() :]
    if len(rest) != int(found.group(2)) or zlib.crc32(rest) != int(found.group(1), 16):
        raise UnreadableFrameError("its bytes fail their checksum")
    return data


def encode_frame(frame: Frame, jpeg_quality: int, offset_ns: int = 0) -> tuple[int, bytes]:
    """(bag timestamp ns, serialized CompressedImage) for one frame; offset_ns maps its
    clock to the bag's (module docstring)."""
    t_ns = t_s_to_ns(frame.t_s, offset_ns)
    msg = camservo_typestore().types[IMAGE_MSGTYPE](
        header=_header(t_ns, IMAGE_FRAME_ID),
        format=IMAGE_FORMAT,
        data=with_checksum(encode_jpeg(frame.image_bgr, jpeg_quality)),
    )
    return t_ns, _serialize(msg, IMAGE_MSGTYPE)


def decode_frame(raw: bytes, t_ns: int, index: int, offset_ns: int = 0) -> Frame:
    """A Frame from a serialized CompressedImage; t_s is the bag timestamp less offset_ns,
    as in times_s.

    UnreadableFrameError (the reason) when the message, its checksum or its JPEG is damaged:
    a frame that fails its checksum is never decoded, so libjpeg says nothing of it."""
    try:
        msg = _deserialize(raw, IMAGE_MSGTYPE)
    except Exception as exc:  # rosbags raises assorted errors on damaged CDR
        raise UnreadableFrameError("its message does not deserialize") from exc
    data = checked_jpeg(np.asarray(msg.data, dtype=np.uint8))
    image_bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image_bgr is None:
        raise UnreadableFrameError("its JPEG does not decode")
    return Frame(image_bgr=image_bgr, t_s=ns_to_t_s(t_ns, offset_ns), index=index)


def encode_command(t_s: float, twist: Twist, offset_ns: int = 0) -> tuple[int, bytes]:
    return encode_command_ns(t_s_to_ns(t_s, offset_ns), twist)


def encode_command_ns(t_ns: int, twist: Twist) -> tuple[int, bytes]:
    """A TwistStamped as the link puts it on the wire, stamped t_ns (bag ns)."""
    types = camservo_typestore().types
    vector3 = types["geometry_msgs/msg/Vector3"]
    msg = types[CMD_VEL_MSGTYPE](
        header=_header(t_ns, CMD_VEL_FRAME_ID),
        twist=types["geometry_msgs/msg/Twist"](
            linear=vector3(x=float(twist.v_mps), y=0.0, z=0.0),
            angular=vector3(x=0.0, y=0.0, z=float(twist.omega_radps)),
        ),
    )
    return t_ns, _serialize(msg, CMD_VEL_MSGTYPE)


def decode_command(raw: bytes, offset_ns: int = 0) -> tuple[float, Twist]:
    msg = _deserialize(raw, CMD_VEL_MSGTYPE)
    twist = Twist(v_mps=float(msg.twist.linear.x), omega_radps=float(msg.twist.angular.z))
    return ns_to_t_s(_stamp_ns(msg.header), offset_ns), twist


def encode_truth(truth: GroundTruth, offset_ns: int = 0) -> tuple[int, bytes]:
    t_ns = t_s_to_ns(truth.t_s, offset_ns)
    box_valid = truth.box is not None
    xyxy_px = truth.box.xyxy_px if truth.box is not None else (0.0, 0.0, 0.0, 0.0)
    msg = camservo_typestore().types[TRUTH_MSGTYPE](
        header=_header(t_ns, TRUTH_FRAME_ID),
        frame_index=int(truth.frame_index),
        x_m=float(truth.x_m),
        y_m=float(truth.y_m),
        yaw_rad=float(truth.yaw_rad),
        phi_image_rad=float(truth.phi_image_rad),
        box_valid=box_valid,
        box_xyxy_px=np.asarray(xyxy_px, dtype=np.float64),
        visible_fraction=float(truth.visible_fraction),
    )
    return t_ns, _serialize(msg, TRUTH_MSGTYPE)


def decode_truth(raw: bytes, offset_ns: int = 0) -> GroundTruth:
    msg = _deserialize(raw, TRUTH_MSGTYPE)
    return GroundTruth(
        frame_index=int(msg.frame_index),
        t_s=ns_to_t_s(_stamp_ns(msg.header), offset_ns),
        x_m=float(msg.x_m),
        y_m=float(msg.y_m),
        yaw_rad=float(msg.yaw_rad),
        phi_image_rad=float(msg.phi_image_rad),
        box=Box.from_xyxy(msg.box_xyxy_px) if msg.box_valid else None,
        visible_fraction=float(msg.visible_fraction),
    )


def encode_detection(t_ns: int, box: Box | None, score: float) -> bytes:
    """The robot's box as the pipeline saw it in the frame stamped t_ns (None: not found)."""
    msg = camservo_typestore().types[DETECTION_MSGTYPE](
        header=_header(t_ns, IMAGE_FRAME_ID),
        detected=box is not None,
        box_xyxy_px=np.asarray(box.xyxy_px if box else (0.0, 0.0, 0.0, 0.0), dtype=np.float64),
        score=float(score if box else 0.0),
    )
    return _serialize(msg, DETECTION_MSGTYPE)


def decode_detection(raw: bytes, offset_ns: int = 0) -> tuple[float, Box | None, float]:
    msg = _deserialize(raw, DETECTION_MSGTYPE)
    box = Box.from_xyxy(msg.box_xyxy_px) if msg.detected else None
    return ns_to_t_s(_stamp_ns(msg.header), offset_ns), box, float(msg.score)


def encode_reason(why: str) -> bytes:
    """A published command's reason (PUBLISH_REASONS) as a std_msgs/String."""
    msg = camservo_typestore().types[REASON_MSGTYPE](data=why)
    return _serialize(msg, REASON_MSGTYPE)


def decode_reason(raw: bytes) -> str:
    return str(_deserialize(raw, REASON_MSGTYPE).data)


def write_frame_index(bag_dir: Path, stamps_ns: list[int] | np.ndarray) -> None:
    """Write the frame index sidecar atomically, sorted as the bag yields the frames."""
    stamps = np.sort(np.asarray(stamps_ns, dtype=np.int64), kind="stable")
    target = bag_dir / FRAME_INDEX_FILENAME
    tmp = target.with_name(target.name + ".tmp")
    with tmp.open("wb") as f:
        np.save(f, stamps, allow_pickle=False)
    os.replace(tmp, target)


# What numpy raises on a damaged .npy: its header is parsed as Python literals.
_NPY_ERRORS = (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError, MemoryError)


def read_frame_index(bag_dir: Path, expected_count: int) -> np.ndarray | None:
    """The sidecar's timestamps, or None when it is missing, unreadable or does not fit."""
    try:
        # Mapped, then copied: a damaged header may claim any length, and mapping refuses
        # one longer than the file where loading would first allocate it (terabytes).
        stamps = np.array(np.load(bag_dir / FRAME_INDEX_FILENAME, mmap_mode="r"))
    except _NPY_ERRORS:
        return None
    ok = (
        stamps.dtype == np.int64
        and stamps.ndim == 1
        and len(stamps) == expected_count
        and bool(np.all(np.diff(stamps) >= 0))
    )
    return stamps if ok else None

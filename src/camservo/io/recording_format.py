"""The on-disk format of a session recording: topics, message types and their conversions.

A recording is a rosbag2 bag in MCAP storage, so Foxglove and `ros2 bag` open it as is. It
uses standard message types where they exist and one custom type for simulator truth. Bag
message timestamps are the stamped times (header.stamp) in nanoseconds.

Each frame's JPEG carries its own checksum: a comment segment (which every decoder skips)
with the CRC-32 and length of the JPEG's other bytes. MCAP as rosbags writes it has no
checksum, and a JPEG with flipped bytes still decodes, to a wrong picture, with no more
than libjpeg's "Corrupt JPEG data" on stderr. Recordings made before the checksum are
read as before: only a frame that does not decode at all is found unreadable.
"""

from __future__ import annotations

import functools
import math
import os
import re
import tokenize
import zlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from camservo.errors import CamservoError
from camservo.truth import GroundTruth
from camservo.types import Box, Frame, Twist

IMAGE_TOPIC = "/camera/image/compressed"
CMD_VEL_TOPIC = "/cmd_vel"
TRUTH_TOPIC = "/sim/truth"
DETECTION_TOPIC = "/camservo/detection"

IMAGE_MSGTYPE = "sensor_msgs/msg/CompressedImage"
CMD_VEL_MSGTYPE = "geometry_msgs/msg/TwistStamped"
TRUTH_MSGTYPE = "camservo_msgs/msg/SimTruth"
DETECTION_MSGTYPE = "camservo_msgs/msg/RobotDetection"

TOPIC_MSGTYPES: dict[str, str] = {
    IMAGE_TOPIC: IMAGE_MSGTYPE,
    CMD_VEL_TOPIC: CMD_VEL_MSGTYPE,
    TRUTH_TOPIC: TRUTH_MSGTYPE,
    DETECTION_TOPIC: DETECTION_MSGTYPE,
}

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
FORMAT_VERSION = "1"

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
    return store


def t_s_to_ns(t_s: float) -> int:
    """A stamped time in seconds as bag nanoseconds; MCAP stores them unsigned."""
    if not math.isfinite(t_s) or t_s < 0.0:
        raise CamservoError(f"recording times must be finite and >= 0 s, got {t_s!r}")
    return round(float(t_s) * 1e9)


def ns_to_t_s(t_ns: int) -> float:
    return t_ns / 1e9


def new_bag_writer(path: Path) -> Writer:
    """An opened rosbags Writer for an MCAP bag at path, with the standard topics added."""
    writer = Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data(FORMAT_KEY, FORMAT_VERSION)
    writer.open()
    return writer


def add_standard_connections(writer: Writer) -> dict[str, Connection]:
    store = camservo_typestore()
    return {
        topic: writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype in TOPIC_MSGTYPES.items()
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


def encode_frame(frame: Frame, jpeg_quality: int) -> tuple[int, bytes]:
    """(bag timestamp ns, serialized CompressedImage) for one frame."""
    t_ns = t_s_to_ns(frame.t_s)
    msg = camservo_typestore().types[IMAGE_MSGTYPE](
        header=_header(t_ns, IMAGE_FRAME_ID),
        format=IMAGE_FORMAT,
        data=with_checksum(encode_jpeg(frame.image_bgr, jpeg_quality)),
    )
    return t_ns, _serialize(msg, IMAGE_MSGTYPE)


def decode_frame(raw: bytes, t_ns: int, index: int) -> Frame:
    """A Frame from a serialized CompressedImage; t_s is the bag timestamp, as in times_s.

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
    return Frame(image_bgr=image_bgr, t_s=ns_to_t_s(t_ns), index=index)


def encode_command(t_s: float, twist: Twist) -> tuple[int, bytes]:
    t_ns = t_s_to_ns(t_s)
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


def decode_command(raw: bytes) -> tuple[float, Twist]:
    msg = _deserialize(raw, CMD_VEL_MSGTYPE)
    twist = Twist(v_mps=float(msg.twist.linear.x), omega_radps=float(msg.twist.angular.z))
    return ns_to_t_s(_stamp_ns(msg.header)), twist


def encode_truth(truth: GroundTruth) -> tuple[int, bytes]:
    t_ns = t_s_to_ns(truth.t_s)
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


def decode_truth(raw: bytes) -> GroundTruth:
    msg = _deserialize(raw, TRUTH_MSGTYPE)
    return GroundTruth(
        frame_index=int(msg.frame_index),
        t_s=ns_to_t_s(_stamp_ns(msg.header)),
        x_m=float(msg.x_m),
        y_m=float(msg.y_m),
        yaw_rad=float(msg.yaw_rad),
        phi_image_rad=float(msg.phi_image_rad),
        box=Box.from_xyxy(msg.box_xyxy_px) if msg.box_valid else None,
        visible_fraction=float(msg.visible_fraction),
    )


def encode_detection(t_s: float, box: Box | None, score: float) -> tuple[int, bytes]:
    """The robot's box as the pipeline saw it in the frame stamped t_s (None: not found)."""
    t_ns = t_s_to_ns(t_s)
    msg = camservo_typestore().types[DETECTION_MSGTYPE](
        header=_header(t_ns, IMAGE_FRAME_ID),
        detected=box is not None,
        box_xyxy_px=np.asarray(box.xyxy_px if box else (0.0, 0.0, 0.0, 0.0), dtype=np.float64),
        score=float(score if box else 0.0),
    )
    return t_ns, _serialize(msg, DETECTION_MSGTYPE)


def decode_detection(raw: bytes) -> tuple[float, Box | None, float]:
    msg = _deserialize(raw, DETECTION_MSGTYPE)
    box = Box.from_xyxy(msg.box_xyxy_px) if msg.detected else None
    return ns_to_t_s(_stamp_ns(msg.header)), box, float(msg.score)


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

"""ROS 2 messages on the wire without ROS: CDR bytes of geometry_msgs Twist and TwistStamped.

rosbags serialises them exactly as a ROS 2 node would (little-endian CDR with its 4-byte
encapsulation header), which is what zenoh-bridge-ros2dds and rmw_zenoh carry. TwistStamped
is the default: Jazzy's diff_drive_controller, TurtleBot 4 and Clearpath robots take it.

Two wires carry the bytes over Zenoh: "bridge", the plain payload on the topic's name as
zenoh-bridge-ros2dds maps it (`cmd_vel`), and "rmw_zenoh", ROS 2's own Zenoh middleware
(its key, attachment and liveliness tokens: camservo.io.rmw_zenoh).
"""

from __future__ import annotations

import functools
from typing import Literal

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from camservo.errors import CamservoError
from camservo.types import Twist

TwistType = Literal["Twist", "TwistStamped"]
Wire = Literal["bridge", "rmw_zenoh"]
MSGTYPES = {"Twist": "geometry_msgs/msg/Twist", "TwistStamped": "geometry_msgs/msg/TwistStamped"}


@functools.cache
def ros2_typestore() -> Typestore:
    """ROS 2 Jazzy's standard message types (their type hashes are Jazzy's)."""
    # Not the recording typestore: that module imports OpenCV, which the robot agent's
    # computer (a Raspberry Pi) need not have.
    return get_typestore(Stores.ROS2_JAZZY)


def _twist_msg(twist: Twist) -> object:
    types = ros2_typestore().types
    v3 = types["geometry_msgs/msg/Vector3"]
    return types["geometry_msgs/msg/Twist"](
        linear=v3(x=float(twist.v_mps), y=0.0, z=0.0),
        angular=v3(x=0.0, y=0.0, z=float(twist.omega_radps)),
    )


def twist_to_cdr(
    twist: Twist,
    msg_type: TwistType = "TwistStamped",
    t_s: float = 0.0,
    frame_id: str = "base_link",
) -> bytes:
    """CDR bytes of the command; a TwistStamped carries t_s in its header."""
    store = ros2_typestore()
    if msg_type == "Twist":
        return bytes(store.serialize_cdr(_twist_msg(twist), MSGTYPES["Twist"]))
    types = store.types
    sec = int(t_s)
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t_s - sec) * 1e9))
    msg = types[MSGTYPES["TwistStamped"]](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id), twist=_twist_msg(twist)
    )
    return bytes(store.serialize_cdr(msg, MSGTYPES["TwistStamped"]))


def cdr_to_twist(payload: bytes, msg_type: TwistType = "TwistStamped") -> Twist:
    """The command in CDR bytes; CamservoError for bytes that are not such a message.

    rosbags checks the message fills the bytes, so a Twist read as a TwistStamped (or the
    other way round) is refused rather than misread."""
    try:
        msg = ros2_typestore().deserialize_cdr(bytes(payload), MSGTYPES[msg_type])
        twist = msg if msg_type == "Twist" else msg.twist
        return Twist(float(twist.linear.x), float(twist.angular.z))
    except Exception as err:  # rosbags raises several kinds for short or garbled bytes
        reason = " ".join(str(err).split()) or type(err).__name__
        raise CamservoError(
            f"payload of {len(payload)} bytes is not a {msg_type}: {reason}"
        ) from err

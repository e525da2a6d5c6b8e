"""ROS 2 messages on the wire without ROS: CDR bytes of geometry_msgs Twist and TwistStamped.

rosbags serialises them exactly as a ROS 2 node would (little-endian CDR with its 4-byte
encapsulation header), which is what zenoh-bridge-ros2dds and rmw_zenoh carry.
"""

from __future__ import annotations

from typing import Literal

from camservo.errors import CamservoError
from camservo.io.recording_format import camservo_typestore
from camservo.types import Twist

TwistType = Literal["Twist", "TwistStamped"]
MSGTYPES = {"Twist": "geometry_msgs/msg/Twist", "TwistStamped": "geometry_msgs/msg/TwistStamped"}


def _twist_msg(twist: Twist) -> object:
    types = camservo_typestore().types
    v3 = types["geometry_msgs/msg/Vector3"]
    return types["geometry_msgs/msg/Twist"](
        linear=v3(x=float(twist.v_mps), y=0.0, z=0.0),
        angular=v3(x=0.0, y=0.0, z=float(twist.omega_radps)),
    )


def twist_to_cdr(
    twist: Twist, msg_type: TwistType = "Twist", t_s: float = 0.0, frame_id: str = "base_link"
) -> bytes:
    """CDR bytes of the command; a TwistStamped carries t_s in its header."""
    store = camservo_typestore()
    if msg_type == "Twist":
        return bytes(store.serialize_cdr(_twist_msg(twist), MSGTYPES["Twist"]))
    types = store.types
    sec = int(t_s)
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t_s - sec) * 1e9))
    msg = types[MSGTYPES["TwistStamped"]](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id), twist=_twist_msg(twist)
    )
    return bytes(store.serialize_cdr(msg, MSGTYPES["TwistStamped"]))


def cdr_to_twist(payload: bytes, msg_type: TwistType = "Twist") -> Twist:
    """The command in CDR bytes; CamservoError for bytes that are not such a message."""
    try:
        msg = camservo_typestore().deserialize_cdr(bytes(payload), MSGTYPES[msg_type])
        twist = msg if msg_type == "Twist" else msg.twist
        return Twist(float(twist.linear.x), float(twist.angular.z))
    except Exception as err:  # rosbags raises several kinds for short or garbled bytes
        raise CamservoError(f"payload of {len(payload)} bytes is not a {msg_type}: {err}") from err

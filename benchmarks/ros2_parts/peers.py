"""ROS 2 peers that take cmd_vel as a robot's side of each wire does, written apart from
camservo's own codec (rosbags' Jazzy typestore decodes; nothing of camservo.io parses).

BridgePeer: zenoh-bridge-ros2dds. The bridge subscribes to the Zenoh key named as the
ROS 2 topic without its leading slash (`cmd_vel` for /cmd_vel) and hands the payload,
plain CDR with its encapsulation header, to DDS as it came; it needs no attachment.
"""

from __future__ import annotations

import threading
import time

from rosbags.typesys import Stores, get_typestore

from camservo.io.zenoh_link import ZenohConfig, open_session

STORE = get_typestore(Stores.ROS2_JAZZY)
MSGTYPES = {"Twist": "geometry_msgs/msg/Twist", "TwistStamped": "geometry_msgs/msg/TwistStamped"}
STAMP_SLACK_S = 5.0  # a TwistStamped's stamp is the sender's clock: this machine's here


def decode(payload: bytes, msg_type: str) -> tuple[float, float, float | None]:
    """(v_mps, omega_radps, stamp_s or None) of a CDR payload; ValueError if it is not."""
    try:
        msg = STORE.deserialize_cdr(payload, MSGTYPES[msg_type])
    except Exception as err:  # rosbags raises several kinds on bad bytes
        raise ValueError(f"not a {msg_type}: {err}") from err
    if msg_type == "Twist":
        return float(msg.linear.x), float(msg.angular.z), None
    stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return float(msg.twist.linear.x), float(msg.twist.angular.z), stamp_s


class CommandLog:
    """The commands a peer decoded, the payloads it could not, and the verdict."""

    def __init__(self, msg_type: str) -> None:
        self.msg_type = msg_type
        self.lock = threading.Lock()
        self.commands: list[tuple[float, float, float]] = []  # (t_s, v_mps, omega_radps)
        self.refused: list[str] = []

    def take(self, payload: bytes) -> None:
        try:
            v_mps, omega_radps, stamp_s = decode(payload, self.msg_type)
            if stamp_s is not None and abs(stamp_s - time.time()) > STAMP_SLACK_S:
                raise ValueError(f"header stamp {stamp_s:.3f} is not this machine's time")
        except ValueError as err:
            with self.lock:
                self.refused.append(str(err))
            return
        with self.lock:
            self.commands.append((time.monotonic(), v_mps, omega_radps))

    def refuse(self, why: str) -> None:
        with self.lock:
            self.refused.append(why)

    def summary(self) -> dict:
        with self.lock:
            commands, refused = list(self.commands), list(self.refused)
        driving = sum(1 for _, v, w in commands if v != 0.0 or w != 0.0)
        stopped = bool(commands) and commands[-1][1:] == (0.0, 0.0)
        return {
            "received": len(commands),
            "driving": driving,
            "ends_stopped": stopped,
            "refused": len(refused),
            "first_refusal": refused[0] if refused else None,
            "ok": driving > 0 and stopped and not refused,
        }


class BridgePeer:
    """What zenoh-bridge-ros2dds takes from Zenoh for the ROS 2 topic /<key>."""

    def __init__(self, where: str, msg_type: str, key: str = "cmd_vel") -> None:
        self.log = CommandLog(msg_type)
        self.session = open_session(ZenohConfig(mode="client", connect=[where], listen=[]))
        self.sub = self.session.declare_subscriber(
            key, lambda sample: self.log.take(sample.payload.to_bytes())
        )

    def summary(self) -> dict:
        return {"style": "zenoh-bridge-ros2dds", **self.log.summary()}

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()

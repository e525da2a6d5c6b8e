"""A ROS 2 robot over Zenoh: TwistStamped (or Twist) CDR on cmd_vel, on one of two wires.

Wire "bridge": zenoh-bridge-ros2dds maps the ROS 2 topic /cmd_vel to the Zenoh key
`cmd_vel` with the plain CDR payload, so a robot running the bridge takes these commands
with no ROS on this machine. Wire "rmw_zenoh": the robot's ROS 2 runs rmw_zenoh_cpp, and
the link publishes as one of its publishers does (camservo.io.rmw_zenoh: the key with the
domain, type and type hash, an attachment on every sample, the node's and publisher's
liveliness tokens), so its ROS 2 graph sees a node `camservo` publishing /cmd_vel.

The link re-sends the last command at a fixed rate (a dropped packet is replaced
within a period), and its own watchdog sends zero when the control loop stops calling
`send` for watchdog_s: a hung loop cannot leave the robot driving. Zero also goes out on
`stop` and `close`. Each command put on the wire is reported to the link's
`published_listener` (RobotLink) with the stamp in its header and why it went out.
"""

from __future__ import annotations

import ipaddress
import json
import re
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Literal

import zenoh
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from camservo.errors import CamservoError
from camservo.io.base import RobotLink
from camservo.io.rmw_zenoh import RmwEndpoint, RmwTopic, ros_topic_problem, sample_attachment
from camservo.io.ros2 import TwistType, Wire, cdr_to_twist, twist_to_cdr
from camservo.types import STOP, Twist

LINK_NODE_NAME = "camservo"


class ZenohConfig(BaseModel):
    """Where the Zenoh session connects and listens, and how peers prove who they are.

    A Zenoh config file (config_file), when given, is the base; every setting here that
    is not None goes on top of it. Without a file the session listens on loopback only,
    connects nowhere and does not scout by multicast.

    Authentication: `user` and `password_file` are this side's credentials; `users_file`
    (lines `user:password`) is who may connect to this side's listeners. TLS (`tls/`
    endpoints): `tls_ca` checks the other side's certificate; `tls_cert` and `tls_key`
    are this side's. With all three, TLS is mutual: a listener admits only peers with a
    certificate from tls_ca, and a connecting side shows its own.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    mode: Literal["peer", "client"] | None = Field(None, description="peer unless the file says")
    connect: list[str] | None = Field(None, description='e.g. ["tcp/192.168.1.20:7447"]')
    listen: list[str] | None = Field(None, description='default ["tcp/127.0.0.1:0"]')
    multicast_scouting: bool | None = Field(None, description="default false")
    config_file: Path | None = Field(None, description="a Zenoh JSON5 config, the base")
    user: str | None = Field(None, min_length=1, description="this side's user name")
    password_file: Path | None = Field(None, description="file holding this side's password")
    users_file: Path | None = Field(
        None, description="lines `user:password`: who may connect to our listeners"
    )
    tls_ca: Path | None = Field(None, description="CA certificate (PEM) the peers' must chain to")
    tls_cert: Path | None = Field(None, description="this side's TLS certificate (PEM)")
    tls_key: Path | None = Field(None, description="this side's TLS private key (PEM)")

    @model_validator(mode="after")
    def _pairs(self) -> ZenohConfig:
        if (self.user is None) != (self.password_file is None):
            raise ValueError("user and password_file go together: give both or neither")
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("tls_cert and tls_key go together: give both or neither")
        return self

    @property
    def mutual_tls(self) -> bool:
        return None not in (self.tls_ca, self.tls_cert, self.tls_key)


def _readable(path: Path, what: str) -> str:
    if not path.is_file():
        raise CamservoError(f"Zenoh {what} {str(path)!r} does not exist")
    return str(path)


def _password(path: Path) -> str:
    try:
        password = path.read_text().rstrip("\r\n")
    except (OSError, UnicodeDecodeError) as err:
        raise CamservoError(f"Zenoh password file {str(path)!r} cannot be read: {err}") from err
    if not password:
        raise CamservoError(f"Zenoh password file {str(path)!r} is empty")
    return password


def _settings(cfg: ZenohConfig) -> dict[str, object]:
    """The Zenoh config keys this config sets, by path (for zenoh 1.10's schema)."""
    base = cfg.config_file is None
    out: dict[str, object] = {}
    if cfg.mode is not None or base:
        out["mode"] = cfg.mode or "peer"
    if cfg.connect is not None or base:
        out["connect/endpoints"] = cfg.connect or []
    if cfg.listen is not None or base:
        out["listen/endpoints"] = ["tcp/127.0.0.1:0"] if cfg.listen is None else cfg.listen
    if cfg.multicast_scouting is not None or base:
        out["scouting/multicast/enabled"] = bool(cfg.multicast_scouting)
    if cfg.user is not None and cfg.password_file is not None:
        out["transport/auth/usrpwd/user"] = cfg.user
        out["transport/auth/usrpwd/password"] = _password(cfg.password_file)
    if cfg.users_file is not None:
        users = _readable(cfg.users_file, "users file")
        out["transport/auth/usrpwd/dictionary_file"] = users
    tls = "transport/link/tls/"
    if cfg.tls_ca is not None:
        out[tls + "root_ca_certificate"] = _readable(cfg.tls_ca, "TLS CA certificate")
    if cfg.tls_cert is not None and cfg.tls_key is not None:
        cert = _readable(cfg.tls_cert, "TLS certificate")
        key = _readable(cfg.tls_key, "TLS private key")
        out |= {tls + "listen_certificate": cert, tls + "listen_private_key": key}
        out |= {tls + "connect_certificate": cert, tls + "connect_private_key": key}
    if cfg.mutual_tls:
        out[tls + "enable_mtls"] = True
    return out


def zenoh_reason(err: BaseException) -> str:
    """Zenoh's message without the Rust source locations it carries."""
    text = re.sub(r"\s+at \S+\.rs(:\d+)*", "", str(err)).strip()
    return text.replace("\n", " ") or type(err).__name__


def _where(cfg: ZenohConfig) -> str:
    if cfg.config_file is not None:
        return f"config {str(cfg.config_file)!r}"
    return f"connect {cfg.connect or []}, listen {cfg.listen or ['tcp/127.0.0.1:0']}"


def zenoh_config(cfg: ZenohConfig) -> zenoh.Config:
    """The zenoh.Config that cfg describes; a bad file or value is one line."""
    if cfg.config_file is not None:
        _readable(cfg.config_file, "config")
    try:
        conf = zenoh.Config.from_file(str(cfg.config_file)) if cfg.config_file else zenoh.Config()
        for key, value in _settings(cfg).items():
            conf.insert_json5(key, json.dumps(value))
    except CamservoError:
        raise
    except Exception as err:  # zenoh raises its own ZError for bad files and values
        raise CamservoError(f"Zenoh config ({_where(cfg)}): {zenoh_reason(err)}") from err
    return conf


def open_session(cfg: ZenohConfig) -> zenoh.Session:
    conf = zenoh_config(cfg)
    try:
        return zenoh.open(conf)
    except Exception as err:  # zenoh raises its own ZError for bad endpoints, ports in use
        raise CamservoError(
            f"Zenoh session ({_where(cfg)}) could not open: {zenoh_reason(err)}"
        ) from err


# Endpoints that never leave this machine, and those whose peers TLS can authenticate.
LOCAL_PROTOCOLS = frozenset({"unixsock-stream", "unixpipe"})
TLS_PROTOCOLS = frozenset({"tls", "quic"})


def is_loopback(endpoint: str) -> bool:
    """Whether a Zenoh endpoint (`proto/host:port[?...][#...]`) stays on this machine."""
    proto, _, address = endpoint.partition("/")
    if proto in LOCAL_PROTOCOLS:
        return True
    address = re.split(r"[?#]", address, maxsplit=1)[0]
    host = address.rsplit(":", 1)[0] if ":" in address else address
    host = host.removeprefix("[").removesuffix("]")
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may be any address
        return False


def unguarded_listeners(cfg: ZenohConfig) -> list[str]:
    """The listen endpoints that admit any peer on the network: not loopback, with no
    user/password dictionary, no known public keys and no mutual TLS. Read from the
    config Zenoh would run (a config file's settings and zenoh's defaults included)."""
    effective = json.loads(str(zenoh_config(cfg)))
    endpoints = effective["listen"]["endpoints"]
    if isinstance(endpoints, dict):  # per-mode lists, as zenoh's defaults are
        endpoints = endpoints.get(effective.get("mode") or "peer") or []
    auth = effective["transport"]["auth"]
    if auth["usrpwd"].get("dictionary_file") or auth["pubkey"].get("known_keys_file"):
        return []
    tls = effective["transport"]["link"]["tls"]
    mutual = bool(tls.get("enable_mtls") and tls.get("root_ca_certificate"))
    return [
        ep
        for ep in endpoints
        if not is_loopback(ep) and not (mutual and ep.partition("/")[0] in TLS_PROTOCOLS)
    ]


def _valid_key(key: str) -> str:
    try:
        zenoh.KeyExpr(key)
    except Exception as err:  # zenoh's ZError
        raise ValueError(f"{key!r} is not a Zenoh key: {zenoh_reason(err)}") from err
    if "*" in key or "$" in key:
        raise ValueError(f"{key!r} is not one robot's key: no wildcards (* or $*)")
    return key


ZenohKey = Annotated[str, AfterValidator(_valid_key)]
"""A Zenoh key for one robot's commands: `cmd_vel`, `robot1/cmd_vel`; no leading '/'."""


class CmdVelWire(BaseModel):
    """Which topic carries the commands, as which message, on which wire.

    key is the ROS topic name without its leading '/' (`cmd_vel`, `robot1/cmd_vel`): the
    Zenoh key itself on the bridge wire; on rmw_zenoh, part of a key that also names the
    ROS domain, the message type and its hash."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    key: ZenohKey = "cmd_vel"
    msg_type: TwistType = Field("TwistStamped", description="Jazzy's cmd_vel is TwistStamped")
    wire: Wire = Field("bridge", description="bridge: zenoh-bridge-ros2dds; rmw_zenoh: ROS 2's")
    ros_domain_id: int = Field(0, ge=0, le=232, description="ROS_DOMAIN_ID, for rmw_zenoh")

    @model_validator(mode="after")
    def _ros_topic(self) -> CmdVelWire:
        problem = ros_topic_problem(self.key) if self.wire == "rmw_zenoh" else None
        if problem:
            raise ValueError(problem)
        return self

    @property
    def rmw_topic(self) -> RmwTopic:
        return RmwTopic(self.key, self.msg_type, self.ros_domain_id)

    @property
    def wire_key(self) -> str:
        """The Zenoh key the commands travel on."""
        return self.rmw_topic.data_key if self.wire == "rmw_zenoh" else self.key


class ZenohLinkConfig(CmdVelWire):
    zenoh: ZenohConfig = ZenohConfig()
    repeat_hz: float = Field(
        10.0, gt=0, le=200, description="re-send the last command this often (lossy links)"
    )
    watchdog_s: float = Field(
        0.5, gt=0, le=10, description="no send from the loop for this long: zero"
    )
    # The clamp on every command sent; bounded so that no value switches it off.
    max_v_mps: float = Field(0.7, gt=0, le=5.0, description="most forward speed ever sent")
    max_omega_radps: float = Field(3.0, gt=0, le=10.0, description="most turn rate ever sent")


def sample_twist(sample: zenoh.Sample, cfg: CmdVelWire) -> Twist:
    """The command in a sample from cfg's key; CamservoError for anything else (on
    rmw_zenoh, a sample without a well-formed attachment included)."""
    if cfg.wire == "rmw_zenoh":
        sample_attachment(sample)
    return cdr_to_twist(sample.payload.to_bytes(), cfg.msg_type)


class CommandSubscription:
    """The robot's side of cmd_vel: a Zenoh subscriber on cfg's wire key calling on_sample
    and, on rmw_zenoh, the liveliness tokens of node_name and its subscription."""

    def __init__(
        self,
        session: zenoh.Session,
        cfg: CmdVelWire,
        node_name: str,
        on_sample: Callable[[zenoh.Sample], None],
    ) -> None:
        self.subscriber = session.declare_subscriber(cfg.wire_key, on_sample)
        self.rmw: RmwEndpoint | None = None
        if cfg.wire == "rmw_zenoh":
            try:
                self.rmw = RmwEndpoint(session, cfg.rmw_topic, "MS", node_name)
            except BaseException:
                self.subscriber.undeclare()
                raise

    def undeclare(self) -> None:
        self.subscriber.undeclare()
        if self.rmw is not None:
            self.rmw.undeclare()


class ZenohRobotLink(RobotLink):
    def __init__(self, cfg: ZenohLinkConfig, session: zenoh.Session | None = None) -> None:
        self.cfg = cfg
        self._own_session = session is None
        self.session = open_session(cfg.zenoh) if session is None else session
        self.rmw: RmwEndpoint | None = None
        self.publisher = self.session.declare_publisher(cfg.wire_key)
        try:
            if cfg.wire == "rmw_zenoh":
                self.rmw = RmwEndpoint(self.session, cfg.rmw_topic, "MP", LINK_NODE_NAME)
        except BaseException:
            self.publisher.undeclare()
            if self._own_session:
                self.session.close()
            raise
        self._lock = threading.Lock()
        self._last: Twist = STOP
        self._last_call_s = time.monotonic()
        self.sent_count = 0
        self.watchdog_stops = 0
        self._watchdogged = False  # the last command is the watchdog's zero
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._repeat, name="zenoh-cmd-repeat", daemon=True)
        self._thread.start()

    def _publish(self, twist: Twist, why: str) -> None:
        t_ns = time.time_ns()  # the header's stamp and the attachment's, one instant
        payload = twist_to_cdr(twist, self.cfg.msg_type, t_ns / 1e9)
        attachment = None if self.rmw is None else self.rmw.next_attachment(t_ns)
        self.publisher.put(payload, attachment=attachment)
        self.sent_count += 1
        self._report_published(t_ns, twist, why)

    def send(self, twist: Twist, why: str = "send") -> Twist:
        sent = twist.clipped(self.cfg.max_v_mps, self.cfg.max_omega_radps)
        with self._lock:
            if self._closed.is_set():
                raise CamservoError("the Zenoh robot link is closed")
            self._last, self._last_call_s = sent, time.monotonic()
            self._watchdogged = False
            self._publish(sent, why)
        return sent

    def stop(self) -> Twist:
        return self.send(STOP, "stop")

    @property
    def reachable(self) -> bool:
        """A subscriber matches the wire's key: the robot (its bridge, agent or rmw_zenoh
        subscription, which subscribes to exactly that key) is there."""
        try:
            return bool(self.publisher.matching_status.matching)
        except zenoh.ZError:  # a closed session: nothing receives
            return False

    def _repeat(self) -> None:
        period_s = 1.0 / self.cfg.repeat_hz
        while not self._closed.wait(period_s):
            with self._lock:
                stale = time.monotonic() - self._last_call_s > self.cfg.watchdog_s
                if stale and not self._last.is_zero:
                    self._last, self._watchdogged = STOP, True
                    self.watchdog_stops += 1
                self._publish(self._last, "watchdog" if self._watchdogged else "repeat")

    def close(self) -> None:
        if self._closed.is_set():
            return
        with self._lock:
            self._last = STOP
            self._closed.set()
            self._publish(STOP, "stop")
        self._thread.join(timeout=2.0)
        self.publisher.undeclare()
        if self.rmw is not None:
            self.rmw.undeclare()
        if self._own_session:
            self.session.close()

"""What the command line checks as it parses: bounded numbers, ports, Zenoh keys, and the
Zenoh flags that every command opening a Zenoh session shares.

A value out of bounds is a usage error naming the option, shown as one line by
`camservo.cli.main`, before anything opens or moves.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import typer

F = TypeVar("F", bound=Callable[..., Any])


def number(
    gt: float | None = None, ge: float | None = None, le: float | None = None
) -> Callable[[float | None], float | None]:
    """A callback for a float option: finite (no nan, no inf) and within the bounds."""
    limits = {">": gt, ">=": ge, "<=": le}
    bounds = [f"{op} {limit:g}" for op, limit in limits.items() if limit is not None]
    wanted = " and ".join(["a finite number", *bounds])

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        if (
            not math.isfinite(value)
            or (gt is not None and not value > gt)
            or (ge is not None and not value >= ge)
            or (le is not None and not value <= le)
        ):
            raise typer.BadParameter(f"must be {wanted}, not {value:g}")
        return value

    return check


positive = number(gt=0)  # a positive, finite amount


def zenoh_key(value: str | None) -> str | None:
    """A callback for a Zenoh key option: one robot's key, as the links accept it."""
    if value is None:
        return value
    from pydantic import TypeAdapter, ValidationError

    from camservo.io.zenoh_link import ZenohKey  # zenoh loads only for commands with a key

    try:
        return TypeAdapter(ZenohKey).validate_python(value)
    except ValidationError as err:
        raise typer.BadParameter(err.errors()[0]["msg"].removeprefix("Value error, ")) from err


def folder_name(value: str) -> str:
    """A callback for a name that becomes one folder: not empty, no path separators."""
    if not value or value in (".", "..") or "/" in value or "\\" in value:
        raise typer.BadParameter(f"must be a plain folder name, not {value!r}")
    return value


def port_option(help: str) -> Any:
    """A TCP port option: 1 to 65535."""
    return typer.Option(min=1, max=65535, help=f"{help} (1 to 65535)")


# Resolved: the deployment keeps the flags it was given, and may run from elsewhere.
_FILE = {"exists": True, "dir_okay": False, "readable": True, "resolve_path": True}

# Name of the flag's parameter -> (ZenohConfig field, the option). Why these: credentials
# and TLS files are what a robot on a shared network needs; every other Zenoh setting
# (access control, public keys, QUIC, ...) goes in --zenoh-config, which they go on top of.
ZENOH_FLAGS: dict[str, tuple[str, Any]] = {
    "zenoh_config": (
        "config_file",
        typer.Option(help="Zenoh JSON5 config file, the base for the flags below", **_FILE),
    ),
    "zenoh_user": ("user", typer.Option(help="user name this side authenticates with")),
    "zenoh_password_file": (
        "password_file",
        typer.Option(help="file holding that user's password (kept off the command line)", **_FILE),
    ),
    "zenoh_users_file": (
        "users_file",
        typer.Option(help="lines 'user:password': who may connect to this side", **_FILE),
    ),
    "tls_ca": (
        "tls_ca",
        typer.Option(help="TLS CA certificate (PEM) that checks the other side", **_FILE),
    ),
    "tls_cert": ("tls_cert", typer.Option(help="this side's TLS certificate (PEM)", **_FILE)),
    "tls_key": (
        "tls_key",
        typer.Option(help="this side's TLS private key (PEM); with --tls-ca: mutual TLS", **_FILE),
    ),
}
_TYPES = {"zenoh_user": str | None}
LISTENER_ONLY = ("zenoh_users_file",)


def zenoh_flags(listens: bool) -> Callable[[F], F]:
    """Give a command the shared Zenoh flags; it receives the ZenohConfig fields they set
    (those given) as the keyword `zenoh_settings`. Only commands whose session listens
    for peers (`listens`) take --zenoh-users-file."""
    names = [n for n in ZENOH_FLAGS if listens or n not in LISTENER_ONLY]

    def wrap(command: F) -> F:
        signature = inspect.signature(command, eval_str=True)
        own = [p for p in signature.parameters.values() if p.name != "zenoh_settings"]
        added = [
            inspect.Parameter(
                name,
                inspect.Parameter.KEYWORD_ONLY,
                default=None,
                annotation=Annotated[_TYPES.get(name, Path | None), ZENOH_FLAGS[name][1]],
            )
            for name in names
        ]

        @functools.wraps(command)
        def run(**given: Any) -> Any:
            chosen = {ZENOH_FLAGS[n][0]: given.pop(n) for n in names}
            settings = {field: value for field, value in chosen.items() if value is not None}
            return command(**given, zenoh_settings=settings)

        params = own + added
        run.__signature__ = signature.replace(parameters=params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        return run  # type: ignore[return-value]

    return wrap


# The devices' kinds (camservo.io.devices.DeviceKind, which loads the camera's OpenCV).
DeviceKindName = Literal["sim", "sim_service", "real"]

# The message a robot takes, as the command line names it. Spelt out here rather than
# imported so that parsing loads no ROS or Zenoh code (a test holds them equal to
# camservo.io.ros2's TwistType and Wire).
TwistTypeName = Literal["TwistStamped", "Twist"]
WireName = Literal["bridge", "rmw_zenoh"]
MAX_ROS_DOMAIN_ID = 232  # ROS 2's highest domain id on Linux (ports stay below 65535)

_MSG_TYPE_HELP = (
    "ROS 2 message on the key: TwistStamped (ROS 2 Jazzy's default) or Twist (Humble and "
    "older, or a robot set up so)"
)
_WIRE_HELP = (
    "how the ROS 2 side is reached: bridge (zenoh-bridge-ros2dds or camservo robot-agent "
    "on the robot) or rmw_zenoh (ROS 2's own Zenoh middleware: no bridge needed)"
)
_DOMAIN_HELP = f"ROS_DOMAIN_ID of the robot's ROS 2 (0 to {MAX_ROS_DOMAIN_ID})"
_OF_DEPLOYMENT = "; default: the deployment's devices.robot.{}"

# For the commands on a deployment (spin, wander, follow, gui): None keeps the block's.
DeployMsgTypeOpt = Annotated[
    TwistTypeName | None,
    typer.Option(
        help=_MSG_TYPE_HELP
        + _OF_DEPLOYMENT.format("msg_type")
        + " (TwistStamped unless it says Twist)"
    ),
]
DeployWireOpt = Annotated[
    WireName | None, typer.Option(help=_WIRE_HELP + _OF_DEPLOYMENT.format("wire") + " (bridge)")
]
DeployDomainOpt = Annotated[
    int | None,
    typer.Option(
        min=0, max=MAX_ROS_DOMAIN_ID, help=_DOMAIN_HELP + _OF_DEPLOYMENT.format("ros_domain_id")
    ),
]
# For the processes that stand for the robot (robot-agent, sim serve): None is their
# config's default (TwistStamped, bridge, domain 0), said in the help.
AgentMsgTypeOpt = Annotated[
    TwistTypeName | None, typer.Option(help=_MSG_TYPE_HELP + "; default TwistStamped")
]
AgentWireOpt = Annotated[WireName | None, typer.Option(help=_WIRE_HELP + "; default bridge")]
AgentDomainOpt = Annotated[
    int | None, typer.Option(min=0, max=MAX_ROS_DOMAIN_ID, help=_DOMAIN_HELP + "; default 0")
]


def message_fields(
    msg_type: str | None, wire: str | None, ros_domain_id: int | None
) -> dict[str, object]:
    """The robot message's config fields the command line set (those given)."""
    chosen = {"msg_type": msg_type, "wire": wire, "ros_domain_id": ros_domain_id}
    return {name: value for name, value in chosen.items() if value is not None}

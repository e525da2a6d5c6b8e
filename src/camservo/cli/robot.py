"""`camservo robot-agent`: the process that runs on the robot's own computer."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

import typer

from camservo.cli.events import console, report
from camservo.cli.params import (
    AgentDomainOpt,
    AgentMsgTypeOpt,
    AgentWireOpt,
    message_fields,
    number,
    zenoh_flags,
    zenoh_key,
)
from camservo.events import Result

if TYPE_CHECKING:
    from camservo.agent.agent import AgentConfig


@zenoh_flags(listens=True)
def robot_agent(
    driver: Annotated[Literal["print", "serial"], typer.Option(help="where commands go")] = "print",
    port: Annotated[str, typer.Option(help="serial port, for --driver serial")] = "/dev/ttyUSB0",
    baud: Annotated[int, typer.Option(min=1, help="serial baud rate")] = 115200,
    key: Annotated[
        str, typer.Option(callback=zenoh_key, help="Zenoh key of the commands")
    ] = "cmd_vel",
    msg_type: AgentMsgTypeOpt = None,
    wire: AgentWireOpt = None,
    ros_domain_id: AgentDomainOpt = None,
    listen: Annotated[
        list[str] | None,
        typer.Option(help="Zenoh endpoint to listen on (repeatable); loopback unless given"),
    ] = None,
    connect: Annotated[list[str] | None, typer.Option(help="Zenoh endpoint to connect to")] = None,
    timeout_s: Annotated[
        float,
        typer.Option(callback=number(gt=0, le=10), help="no command for this long: stop"),
    ] = 0.5,
    insecure: Annotated[
        bool,
        typer.Option(
            "--insecure",
            help="listen beyond loopback with no authentication: anyone there can drive",
        ),
    ] = False,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Take cmd_vel over Zenoh and drive the robot through a driver; stops on silence.

    Beyond loopback it needs peers to authenticate: --zenoh-users-file (with
    --zenoh-user and --zenoh-password-file on the controller), or mutual TLS on tls/
    endpoints (--tls-ca, --tls-cert and --tls-key on both sides); or --insecure.

    It takes what a controller's --msg-type, --wire and --ros-domain-id send: give it the
    same ones (a robot on ROS 2's rmw_zenoh needs no agent and no bridge).
    """
    from camservo.agent.agent import AgentConfig, RobotAgent, check_guarded
    from camservo.agent.drivers import PrintDriver, SerialDriver
    from camservo.io.zenoh_link import ZenohConfig

    default_listen = None if (zenoh_settings or {}).get("config_file") else ["tcp/127.0.0.1:7447"]
    zenoh_cfg = ZenohConfig(
        listen=listen or default_listen, connect=connect, **(zenoh_settings or {})
    )
    cfg = AgentConfig(
        key=key,
        zenoh=zenoh_cfg,
        timeout_s=timeout_s,
        insecure=insecure,
        **message_fields(msg_type, wire, ros_domain_id),
    )
    check_guarded(cfg)  # before a driver opens: a refusal touches no motor
    chosen = SerialDriver(port, baud) if driver == "serial" else PrintDriver()
    try:
        agent = RobotAgent(cfg, chosen)
    except BaseException:
        chosen.close()
        raise
    with agent:
        where = zenoh_cfg.config_file or (zenoh_cfg.listen or []) + (zenoh_cfg.connect or [])
        console.print(
            f"robot agent: {_message(cfg)} on '{key}' via {where}, driver {driver}; Ctrl-C to stop"
        )
        agent.run_forever()
    s = agent.stats
    line = f"stopped: {s.received} commands, {s.malformed} malformed, {s.timeouts} timeouts"
    console.print(line)
    figures = {"received": s.received, "malformed": s.malformed, "timeouts": s.timeouts}
    report(Result("robot-agent", figures, line))


def _message(cfg: AgentConfig) -> str:
    """The message the agent takes, as its first line says it: type, wire and domain."""
    return f"{cfg.msg_type} ({cfg.wire}, ROS domain {cfg.ros_domain_id})"

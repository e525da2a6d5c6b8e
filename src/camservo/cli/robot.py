"""`camservo robot-agent`: the process that runs on the robot's own computer."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import typer
from rich.console import Console

from camservo.cli.params import number, zenoh_flags, zenoh_key

console = Console(soft_wrap=True)


@zenoh_flags(listens=True)
def robot_agent(
    driver: Annotated[Literal["print", "serial"], typer.Option(help="where commands go")] = "print",
    port: Annotated[str, typer.Option(help="serial port, for --driver serial")] = "/dev/ttyUSB0",
    baud: Annotated[int, typer.Option(min=1, help="serial baud rate")] = 115200,
    key: Annotated[
        str, typer.Option(callback=zenoh_key, help="Zenoh key of the commands")
    ] = "cmd_vel",
    msg_type: Annotated[
        Literal["Twist", "TwistStamped"], typer.Option(help="message type")
    ] = "Twist",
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
    """
    from camservo.agent.agent import AgentConfig, RobotAgent, check_guarded
    from camservo.agent.drivers import PrintDriver, SerialDriver
    from camservo.io.zenoh_link import ZenohConfig

    default_listen = None if (zenoh_settings or {}).get("config_file") else ["tcp/127.0.0.1:7447"]
    zenoh_cfg = ZenohConfig(
        listen=listen or default_listen, connect=connect, **(zenoh_settings or {})
    )
    cfg = AgentConfig(
        key=key, msg_type=msg_type, zenoh=zenoh_cfg, timeout_s=timeout_s, insecure=insecure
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
            f"robot agent: {msg_type} on '{key}' via {where}, driver {driver}; Ctrl-C to stop"
        )
        agent.run_forever()
    s = agent.stats
    console.print(f"stopped: {s.received} commands, {s.malformed} malformed, {s.timeouts} timeouts")

"""`camservo robot-agent`: the process that runs on the robot's own computer."""

from __future__ import annotations

from typing import Annotated, Literal

import typer
from rich.console import Console

console = Console(soft_wrap=True)


def robot_agent(
    driver: Annotated[Literal["print", "serial"], typer.Option(help="where commands go")] = "print",
    port: Annotated[str, typer.Option(help="serial port, for --driver serial")] = "/dev/ttyUSB0",
    baud: Annotated[int, typer.Option(help="serial baud rate")] = 115200,
    key: Annotated[str, typer.Option(help="Zenoh key of the commands")] = "cmd_vel",
    msg_type: Annotated[
        Literal["Twist", "TwistStamped"], typer.Option(help="message type")
    ] = "Twist",
    listen: Annotated[
        list[str] | None,
        typer.Option(help="Zenoh endpoint to listen on (repeatable); loopback unless given"),
    ] = None,
    connect: Annotated[list[str] | None, typer.Option(help="Zenoh endpoint to connect to")] = None,
    timeout_s: Annotated[float, typer.Option(help="no command for this long: stop")] = 0.5,
) -> None:
    """Take cmd_vel over Zenoh and drive the robot through a driver; stops on silence."""
    from camservo.agent.agent import AgentConfig, RobotAgent
    from camservo.agent.drivers import PrintDriver, SerialDriver
    from camservo.io.zenoh_link import ZenohConfig

    zenoh_cfg = ZenohConfig(listen=listen or ["tcp/127.0.0.1:7447"], connect=connect or [])
    cfg = AgentConfig(key=key, msg_type=msg_type, zenoh=zenoh_cfg, timeout_s=timeout_s)
    chosen = SerialDriver(port, baud) if driver == "serial" else PrintDriver()
    agent = RobotAgent(cfg, chosen)
    console.print(
        f"robot agent: {msg_type} on '{key}' via {zenoh_cfg.listen + zenoh_cfg.connect}, "
        f"driver {driver}; Ctrl-C to stop"
    )
    agent.run_forever()
    s = agent.stats
    console.print(f"stopped: {s.received} commands, {s.malformed} malformed, {s.timeouts} timeouts")

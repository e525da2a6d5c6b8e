"""`camservo gui`: the operator's web page for one deployment."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from camservo.cli.deploy import CameraOpt, DeployOpt, KeyOpt, ZenohConnectOpt, _moves, console
from camservo.cli.params import (
    DeployDomainOpt,
    DeployMsgTypeOpt,
    DeployWireOpt,
    message_fields,
    port_option,
    zenoh_flags,
)


@_moves
@zenoh_flags(listens=False)
def gui(
    deployment: DeployOpt,
    host: Annotated[
        str, typer.Option(help="address to bind; any but loopback needs a token")
    ] = "127.0.0.1",
    port: Annotated[int, port_option("port of the page")] = 8000,
    camera: CameraOpt = None,
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = None,
    msg_type: DeployMsgTypeOpt = None,
    wire: DeployWireOpt = None,
    ros_domain_id: DeployDomainOpt = None,
    token: Annotated[
        str | None,
        typer.Option(help="token every request must carry; made and printed once if needed"),
    ] = None,
    perception: Annotated[
        str | None,
        typer.Option(help="'module:function' giving the follow step's perception (tests)"),
    ] = None,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Serve the deployment to a browser: live view, teleop, spins, drawing, steps, stop.

    Without --camera it starts the simulator as a service for the deployment's room.
    """
    from camservo.cli.deploy import _open, with_devices

    deploy = _open(deployment, create=True)  # a bad folder is said before the page loads
    from camservo.gui.server import run_gui

    message = message_fields(msg_type, wire, ros_domain_id)
    if message:  # the page opens the deployment's devices: the block says the message
        with_devices(deploy, deploy.load_config(), None, None, None, None, None, message)

    def say(line: str) -> None:
        console.print(line, highlight=False)

    run_gui(
        deployment, host, port, camera, zenoh_connect, key, token, perception, say, zenoh_settings
    )

"""`camservo follow`: drive the robot along the deployment's path, in the simulator or real."""

from __future__ import annotations

from typing import Annotated

import typer

from camservo.cli.deploy import (
    CameraOpt,
    DeployOpt,
    KeyOpt,
    RobotLinkOpt,
    ZenohConnectOpt,
    console,
    zenoh_link,
)
from camservo.deployment import open_deployment


def follow(
    deployment: DeployOpt,
    camera: CameraOpt = None,
    robot: RobotLinkOpt = "zenoh",
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = "cmd_vel",
    seed: Annotated[int, typer.Option(help="simulator: the run's seed")] = 0,
    max_seconds: Annotated[float, typer.Option(help="give up after this long")] = 600.0,
) -> None:
    """Follow the path (follow/path.json) with the trained detector and orientation model."""
    deploy = open_deployment(deployment)
    if camera is None:
        from camservo.sim.follow_sim import follow_in_sim

        result = follow_in_sim(deploy, seed=seed)
        summary = result.summary
        scored = (
            f"; on the floor: max cross-track {100 * result.max_xte_m:.1f} cm, mean "
            f"{100 * result.mean_xte_m:.1f} cm, stopped {100 * result.end_error_m:.1f} cm "
            "from the last corner"
        )
    else:
        from camservo.control.real import follow_real
        from camservo.io.camera import CameraConfig

        link = zenoh_link(zenoh_connect, key)
        summary = follow_real(deploy, CameraConfig(source=camera), link, max_seconds)
        scored = ""
    if summary.completed:
        state = "reached the last corner"
    elif summary.interrupted:
        state = "stopped on request"
    else:
        state = f"stopped: {summary.fault}"
    stops = ", ".join(f"{n} x {k}" for k, n in summary.stops.items()) or "none"
    console.print(
        f"{state} after {summary.seconds:.1f} s ({summary.frames} frames); safety stops: "
        f"{stops}{scored}"
    )
    if not summary.completed and not summary.interrupted:
        raise typer.Exit(1)

"""`camservo sim ...`: the simulator's commands; PyBullet loads only when one runs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from camservo.cli.events import Settings, console, report
from camservo.cli.params import (
    AgentDomainOpt,
    AgentMsgTypeOpt,
    AgentWireOpt,
    message_fields,
    port_option,
    positive,
    zenoh_flags,
    zenoh_key,
)
from camservo.events import Result
from camservo.sim.drive import DRIVES  # numpy only: its names are in --drive's help

if TYPE_CHECKING:
    from camservo.sim.config import SimConfig

app = typer.Typer(
    help="The PyBullet simulator: rooms, robots, snapshots, recordings.", rich_markup_mode=None
)

ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="YAML file with simulator settings (SimConfig)")
]
RoomOpt = Annotated[str | None, typer.Option("--room", help="room name (see `sim rooms`)")]
RobotOpt = Annotated[
    str | None, typer.Option("--robot", help="turtlebot2, husky, longbot, minibot, or a .urdf")
]
SeedOpt = Annotated[int | None, typer.Option("--seed", min=0, help="random seed (0 or more)")]


def resolve_config(
    config: Path | None,
    room: str | None = None,
    robot: str | None = None,
    seed: int | None = None,
    base: SimConfig | None = None,
) -> SimConfig:
    """The config file (else base, else defaults) with the command line's choices on top."""
    from pydantic import ValidationError

    from camservo.config import describe_validation_error, load_config
    from camservo.errors import CamservoError
    from camservo.sim.config import SimConfig

    if config:
        base = load_config(config, SimConfig)
    base = base or SimConfig()
    chosen = {"room": room, "robot": robot, "seed": seed}
    overrides = {k: v for k, v in chosen.items() if v is not None}
    try:
        return SimConfig.model_validate({**base.model_dump(), **overrides})
    except ValidationError as err:
        raise CamservoError(describe_validation_error(err)) from err


@app.command()
def rooms() -> None:
    """List the rooms and the built-in robots."""
    from rich.table import Table

    from camservo.sim.robots import BUILTIN_ROBOTS
    from camservo.sim.rooms import ROOMS

    table = Table(title="Rooms")
    for col in ("name", "title", "floor (m)", "props", "actors"):
        table.add_column(col)
    for r in ROOMS.values():
        size = f"{r.size_x_m:g} x {r.size_y_m:g}"
        table.add_row(r.name, r.title, size, str(len(r.props)), str(len(r.actors)))
    console.print(table)
    robots = Table(title="Robots (or give a path to any .urdf)")
    robots.add_column("name")
    robots.add_column("description")
    for spec in BUILTIN_ROBOTS.values():
        robots.add_row(spec.name, spec.description)
    console.print(robots)


@app.command()
def snapshot(
    out: Annotated[Path, typer.Option("--out", help="PNG file, or a folder with --all")],
    room: RoomOpt = None,
    robot: RobotOpt = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    all_rooms: Annotated[
        bool, typer.Option("--all", help="every room with both built-in robots + contact sheet")
    ] = False,
) -> None:
    """Render one frame of a room with a robot, or of every room with --all."""
    from camservo.sim import session

    cfg = resolve_config(config, room, robot, seed)
    if all_rooms:
        path = session.contact_sheet(out, cfg)
    else:
        path = session.snapshot(cfg, out)
    console.print(f"wrote {path}")
    report(Result("snapshot", {"path": str(path)}, f"wrote {path}"))


@app.command()
def record(
    out: Annotated[Path, typer.Option("--out", help="new rosbag2 folder to write")],
    seconds: Annotated[
        float, typer.Option("--seconds", callback=positive, help="simulated seconds to record")
    ] = 10.0,
    drive: Annotated[
        str, typer.Option("--drive", help=f"drive script: {', '.join(DRIVES)}")
    ] = "random",
    room: RoomOpt = None,
    robot: RobotOpt = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
) -> None:
    """Drive the robot with a script and record camera, commands and ground truth."""
    from camservo.sim import session

    cfg = resolve_config(config, room, robot, seed)
    summary = session.record(cfg, seconds, drive, out)
    state = "interrupted, kept" if summary.interrupted else "wrote"
    line = f"{state} {summary.path}: {summary.frames} frames, {summary.sim_seconds:.1f} s simulated"
    console.print(line)
    figures = {
        "path": str(summary.path),
        "frames": summary.frames,
        "sim_seconds": summary.sim_seconds,
        "interrupted": summary.interrupted,
    }
    report(Result("record", figures, line))


@app.command()
@zenoh_flags(listens=True)
def serve(
    room: RoomOpt = None,
    robot: RobotOpt = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    host: Annotated[str, typer.Option(help="address of the MJPEG stream")] = "127.0.0.1",
    port: Annotated[int, port_option("port of the MJPEG stream")] = 8090,
    zenoh_listen: Annotated[
        list[str] | None, typer.Option(help="Zenoh endpoint for cmd_vel (repeatable)")
    ] = None,
    key: Annotated[
        str, typer.Option(callback=zenoh_key, help="Zenoh key of the commands")
    ] = "cmd_vel",
    msg_type: AgentMsgTypeOpt = None,
    wire: AgentWireOpt = None,
    ros_domain_id: AgentDomainOpt = None,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Run the simulator in real time as a camera (HTTP MJPEG) and a robot (Zenoh cmd_vel).

    Its robot takes what a controller's --msg-type, --wire and --ros-domain-id send (as
    a ROS 2 robot behind a bridge or on rmw_zenoh would): give it the same ones.
    """
    from camservo.interrupt import stop_on_signals
    from camservo.io.zenoh_link import ZenohConfig
    from camservo.sim.serve import ServeConfig, ServeStats
    from camservo.sim.serve import serve as run

    cfg = resolve_config(config, room, robot, seed)
    settings = zenoh_settings or {}
    listen = zenoh_listen or (None if settings.get("config_file") else ["tcp/127.0.0.1:7447"])
    zenoh_cfg = ZenohConfig(listen=listen, **settings)
    message = message_fields(msg_type, wire, ros_domain_id)
    serve_cfg = ServeConfig(host=host, port=port, key=key, zenoh=zenoh_cfg, **message)

    def ready(url: str) -> None:
        where = zenoh_cfg.config_file or listen
        said = f"{serve_cfg.msg_type} ({serve_cfg.wire}, ROS domain {serve_cfg.ros_domain_id})"
        console.print(f"camera {url}  robot: {said} on Zenoh '{key}' at {where}  (Ctrl-C stops)")
        for other in cfg.others:
            console.print(f"robot {other.name} ({other.robot}) on Zenoh '{other.cmd_key}'")

    def rate(stats: ServeStats) -> None:
        if not Settings.quiet:  # its progress, every few seconds
            console.print(f"serving {stats.rate_hz:.1f} frames/s, {stats.commands} commands")

    with stop_on_signals() as stop:
        stats = run(cfg, serve_cfg, stop, ready, rate)
    line = (
        f"served {stats.frames} frames; {stats.commands} commands, {stats.malformed} malformed, "
        f"{stats.timeouts} safety stops"
    )
    console.print(line)
    figures = {
        "frames": stats.frames,
        "commands": stats.commands,
        "malformed": stats.malformed,
        "timeouts": stats.timeouts,
    }
    report(Result("serve", figures, line))

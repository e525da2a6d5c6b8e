"""Entry point of the `camservo` command."""

from __future__ import annotations

import sys
from typing import Annotated

import typer
from rich.console import Console

from camservo.cli import demo, deploy, gui, robot, sim
from camservo.cli.events import EventsFormat, Settings, close_sinks
from camservo.errors import CamservoError

app = typer.Typer(
    name="camservo",
    help="Drive wheeled robots from one fixed, uncalibrated camera.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
app.add_typer(sim.app, name="sim")
app.command()(deploy.spin)
app.command()(deploy.wander)
app.command()(deploy.follow)
app.command()(demo.demo)
app.command("robot-agent")(robot.robot_agent)
app.command()(gui.gui)
app.add_typer(deploy.label_app, name="label")
app.add_typer(deploy.train_app, name="train")

err_console = Console(stderr=True)


@app.callback()
def options(
    events: Annotated[
        EventsFormat,
        typer.Option(help="how steps report: rich on the terminal, or json lines on stdout"),
    ] = "rich",
) -> None:
    """Drive wheeled robots from one fixed, uncalibrated camera."""
    Settings.events = events


def main() -> None:
    """Run the CLI; user errors print as one line, never a traceback.

    Typer's standalone mode handles usage errors and Ctrl-C (exit 1, "Aborted!");
    everything camservo raises for bad input arrives here as a CamservoError.
    """
    try:
        app()
    except CamservoError as err:
        close_sinks()
        err_console.print(f"[bold red]error:[/] {err}", highlight=False, soft_wrap=True)
        sys.exit(2)
    finally:
        close_sinks()

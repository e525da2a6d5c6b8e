"""Entry point of the `camservo` command."""

from __future__ import annotations

import sys
from typing import Annotated

import typer
from pydantic import ValidationError
from rich.console import Console

from camservo.cli import demo, deploy, gui, robot, sim
from camservo.cli.events import EventsFormat, Settings, close_sinks
from camservo.errors import CamservoError
from camservo.interrupt import interrupt_on_signals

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
USER_ERROR = 2


@app.callback()
def options(
    events: Annotated[
        EventsFormat,
        typer.Option(help="how steps report: rich on the terminal, or json lines on stdout"),
    ] = "rich",
) -> None:
    """Drive wheeled robots from one fixed, uncalibrated camera."""
    Settings.events = events


def one_line(err: BaseException) -> str | None:
    """The user's error as one line, or None for an error that is camservo's own bug.

    Bad input reaches here as a usage error (an option out of bounds), a CamservoError,
    a pydantic ValidationError (a config a caller built from it) or an OSError naming
    the file it could not use."""
    from camservo.config import describe_validation_error

    if isinstance(err, typer.TyperException):  # usage errors: bad or unknown options
        ctx = getattr(err, "ctx", None)
        text = err.format_message()
        text = f"{ctx.command_path}: {text}" if ctx is not None else text
    elif isinstance(err, CamservoError):
        text = str(err)
    elif isinstance(err, ValidationError):
        text = f"{err.title}: {describe_validation_error(err)}"
    elif isinstance(err, OSError) and err.filename is not None:
        names = " and ".join(repr(str(f)) for f in (err.filename, err.filename2) if f)
        text = f"{names}: {err.strerror or err}"
    else:
        return None
    return " ".join(text.split())


def run(args: list[str] | None = None) -> int:
    """Run the CLI on args (sys.argv's by default); the exit code."""
    try:
        code = app(args=args, standalone_mode=False)
        return code if isinstance(code, int) else 0
    except typer.Abort:
        err_console.print("aborted", highlight=False)
        return 1
    except (typer.TyperException, CamservoError, ValidationError, OSError) as err:
        if type(err).__name__ == "NoArgsIsHelpError":  # the help is shown already
            return err.exit_code  # type: ignore[union-attr]
        text = one_line(err)
        if text is None:
            raise
        close_sinks()  # a progress bar still drawn would swallow the line
        err_console.print(f"[bold red]error:[/] {text}", highlight=False, soft_wrap=True)
        return (
            getattr(err, "exit_code", USER_ERROR)
            if isinstance(err, typer.TyperException)
            else USER_ERROR
        )
    finally:
        close_sinks()


def main() -> None:
    """Run the CLI; user errors print as one line, never a traceback.

    SIGTERM and SIGHUP unwind as Ctrl-C does (exit 130) wherever no loop handles them,
    so the robot is stopped on the way out whatever was running.
    """
    with interrupt_on_signals():
        code = run()
    sys.exit(code)

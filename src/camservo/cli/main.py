"""Entry point of the `camservo` command: the commands, the global options, the exit code.

Only typer, rich and the CLI's own light modules load here: each command imports what it
runs when it runs, so `camservo robot-agent` (on a robot's small computer), `--version`
and `-h` load no torch, OpenCV, simulator or web server. Exit codes: camservo.cli.outcome.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from camservo.cli import demo, deploy, gui, robot, sim, track
from camservo.cli.events import EventsFormat, Settings, close_sinks, use_settings
from camservo.cli.outcome import (
    INTERNAL_ERROR,
    INTERRUPTED,
    SAFETY_STOP,
    USER_ERROR,
    internal_error,
    one_line,
    print_error,
    print_summary,
    results,
    set_log_level,
)
from camservo.interrupt import interrupt_on_signals

__all__ = ["app", "main", "one_line", "run"]

HELP = {"help_option_names": ["-h", "--help"]}  # the sub-commands inherit it
app = typer.Typer(
    name="camservo",
    help="Drive wheeled robots from one fixed, uncalibrated camera.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings=HELP,
    rich_markup_mode=None,  # plain help text: paragraphs reflow to the terminal
)
app.add_typer(sim.app, name="sim")
app.command()(deploy.spin)
app.command()(deploy.wander)
app.command()(deploy.follow)
app.command()(track.track)
app.command()(demo.demo)
app.command("robot-agent")(robot.robot_agent)
app.command()(gui.gui)
app.add_typer(deploy.label_app, name="label")
app.add_typer(deploy.train_app, name="train")


def _version(shown: bool) -> None:
    if shown:
        from importlib.metadata import PackageNotFoundError, version

        try:
            typer.echo(f"camservo {version('camservo')}")
        except PackageNotFoundError:  # run from a source tree that was never installed
            typer.echo("camservo (version unknown: not installed)")
        raise typer.Exit()


@app.callback()
def options(
    events: Annotated[
        EventsFormat,
        typer.Option(help="how steps report: rich on the terminal, or json lines on stdout"),
    ] = "rich",
    json: Annotated[
        bool,
        typer.Option(
            "--json",
            help="at the end, one JSON object on stdout: exit code, outcome, error and the "
            "step's result (the rest goes to stderr)",
        ),
    ] = False,
    verbose: Annotated[
        bool,
        typer.Option("--verbose", "-v", help="debug logging; an internal error's traceback"),
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="warnings only; no progress bars")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    """Drive wheeled robots from one fixed, uncalibrated camera."""
    if verbose and quiet:
        raise typer.BadParameter("--verbose and --quiet exclude each other", param_hint="-v/-q")
    use_settings(events, quiet, json, verbose)
    set_log_level(verbose, quiet)


def _invoke(args: list[str]) -> tuple[int, str | None]:
    """Run the command; its exit code and its error line (None when it has none)."""
    from pydantic import ValidationError

    from camservo.errors import CamservoError

    try:
        code = app(args=args, standalone_mode=False)
        return (code if isinstance(code, int) else 0), None
    except typer.Abort:  # an EOF where click prompted: the person went away
        return INTERRUPTED, "aborted"
    except (typer.TyperException, CamservoError, ValidationError, OSError) as err:
        if type(err).__name__ == "NoArgsIsHelpError":  # the help is shown already
            return err.exit_code, None  # type: ignore[union-attr]
        text = one_line(err)
        if text is None:
            return INTERNAL_ERROR, internal_error(err)
        code = getattr(err, "exit_code", USER_ERROR)
        return (code if isinstance(err, typer.TyperException) else USER_ERROR), text
    except Exception as err:  # camservo's own bug: one line, not a traceback
        return INTERNAL_ERROR, internal_error(err)


def run(args: list[str] | None = None) -> int:
    """Run the CLI on args (sys.argv's by default); the exit code.

    With --json, a command that ran (or failed) ends with its summary on stdout."""
    args = sys.argv[1:] if args is None else list(args)
    use_settings("rich", quiet=False, json=False, verbose=False)  # until the options say
    try:
        code, error = _invoke(args)
    finally:
        close_sinks()  # a progress bar still drawn would swallow the line
    if error is not None:
        print_error(code, error)
    ended = results or error is not None or code in (SAFETY_STOP, INTERRUPTED)
    if Settings.json and ended:  # not after --help or --version
        print_summary(args, code, error)
    return code


def main() -> None:
    """Run the CLI; user errors print as one line, never a traceback.

    SIGTERM and SIGHUP unwind as Ctrl-C does (exit 130) wherever no loop handles them,
    so the robot is stopped on the way out whatever was running.
    """
    with interrupt_on_signals():
        code = run()
    sys.exit(code)

"""How a command ends: its exit code, its one-line error, and the summary --json prints.

The exit codes (docs/cli.md has the table):
  0  the command did what it was asked (a step stopped on request, Ctrl-C inside a step
     loop that then stopped the robot, is 0 too: it ended as asked);
  2  a usage error or the user's error: a bad option or value, a missing or bad file,
     a step that cannot run yet (one line naming the thing and the problem);
  3  a safety stop ended the step: `follow` stopped before the last corner for a fault
     (its summary's `fault`: a latched safety stop, giving up after safety.give_up_s
     stopped without recovering, the robot link failing, or --max-seconds passing);
  1  an internal error: camservo's own bug (one line, the traceback in a file, or on
     the terminal with --verbose);
  130  interrupted outside a step loop: Ctrl-C, SIGTERM or SIGHUP (the robot was stopped
     on the way out).
"""

from __future__ import annotations

import json
import logging
import sys
import tempfile
import traceback
from typing import Any

from rich.console import Console

from camservo.cli.events import Settings, results

OK = 0
INTERNAL_ERROR = 1
USER_ERROR = 2
SAFETY_STOP = 3
INTERRUPTED = 130

OUTCOMES = {
    OK: "ok",
    INTERNAL_ERROR: "internal error",
    USER_ERROR: "error",
    SAFETY_STOP: "safety stop",
    INTERRUPTED: "interrupted",
}
LOGGER = "camservo"  # the library's loggers are all below it

err_console = Console(stderr=True)


def follow_exit_code(summary: Any) -> int:
    """3 when the follow ended before the last corner for a fault, else 0.

    A completed run and one stopped on request (Ctrl-C, SIGTERM, the page's STOP) end as
    asked. Any other end is a fault the loop recorded in summary.fault."""
    if getattr(summary, "completed", False) or getattr(summary, "interrupted", False):
        return OK
    return SAFETY_STOP if getattr(summary, "fault", None) is not None else OK


class _StderrHandler(logging.StreamHandler):
    """Writes each record to sys.stderr as it is then: --json moves output around, and a
    handler made once per process must not keep a stream that was swapped since."""

    @property  # type: ignore[override]
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, _value) -> None:
        pass


def set_log_level(verbose: bool, quiet: bool) -> None:
    """DEBUG with --verbose, WARNING with --quiet, INFO otherwise, for camservo's loggers;
    their records go to stderr."""
    logger = logging.getLogger(LOGGER)
    logger.setLevel(logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO)
    if not any(getattr(h, "camservo_cli", False) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        handler.camservo_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)


def internal_error(err: BaseException) -> str:
    """The line for camservo's own bug; its traceback printed (--verbose) or in a file."""
    text = " ".join(f"{type(err).__name__}: {err}".split())
    trace = "".join(traceback.format_exception(err))
    if Settings.verbose:
        sys.stderr.write(trace)
        return f"{text} (traceback above)"
    try:
        with tempfile.NamedTemporaryFile(
            "w", prefix="camservo-internal-error-", suffix=".txt", delete=False
        ) as f:
            f.write(trace)
        where = f"traceback in {f.name}"
    except OSError:
        where = "traceback not saved"
    return f"{text} ({where}; --verbose prints it)"


def one_line(err: BaseException) -> str | None:
    """The user's error as one line, or None for an error that is camservo's own bug.

    Bad input reaches here as a usage error (an option out of bounds), a CamservoError,
    a pydantic ValidationError (a config a caller built from it) or an OSError naming
    the file it could not use."""
    import typer
    from pydantic import ValidationError

    from camservo.config import describe_validation_error
    from camservo.errors import CamservoError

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


def print_error(code: int, line: str) -> None:
    """The one line: `error: ...` for the user's, `internal error: ...` for camservo's."""
    what = "internal error" if code == INTERNAL_ERROR else "error"
    err_console.print(f"[bold red]{what}:[/] {line}", highlight=False, soft_wrap=True)


def summary(argv: list[str], code: int, error: str | None) -> dict[str, object]:
    """What --json prints at the end: the exit code, its outcome, the error line if any,
    and the results the command's steps reported (the last one's also at the top)."""
    steps = [{"step": r.step, "figures": r.figures, "message": r.message} for r in results]
    last = steps[-1] if steps else {"step": None, "figures": {}, "message": ""}
    return {
        "argv": list(argv),
        "exit_code": code,
        "outcome": OUTCOMES.get(code, "error"),
        "error": error,
        **last,
        "results": steps,
    }


def print_summary(argv: list[str], code: int, error: str | None) -> None:
    from camservo.events import json_safe  # JSON has no NaN: the events' own rule

    sys.stdout.write(json.dumps(json_safe(summary(argv, code, error))) + "\n")
    sys.stdout.flush()

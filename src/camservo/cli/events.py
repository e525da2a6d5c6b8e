"""How the CLI shows a step's events: rich on a terminal, or JSON lines (`--events json`)
for a parent process (the operator's page runs labelling and training this way).

Every Result a step emits is also kept (`results`), for the summary `--json` prints once
the command ends (`camservo.cli.outcome`)."""

from __future__ import annotations

import sys
from typing import Literal

from rich.console import Console
from rich.progress import Progress as Bars
from rich.progress import TaskID

from camservo.events import Event, EventSink, Loop, Message, Progress, Result, to_json_line

EventsFormat = Literal["rich", "json"]

# What the commands print for a person. On stdout, unless --json keeps stdout for its
# summary: then on stderr (`use_settings`).
console = Console(soft_wrap=True)


class RichEvents:
    """Progress as bars (one per step and unit), messages and results as lines.

    bars False (--quiet): no progress bars; messages (the operator's prompts among them)
    and results still show."""

    def __init__(self, console: Console, bars: bool = True) -> None:
        self.console = console
        self.show_bars = bars
        self.bars: Bars | None = None
        self.tasks: dict[tuple[str, str], TaskID] = {}

    def __call__(self, event: Event) -> None:
        if isinstance(event, Progress):
            if self.show_bars:
                self._progress(event)
        elif isinstance(event, Message):
            style = "[yellow]" if event.level == "warn" else ""
            self.console.print(f"{style}{event.text}", highlight=False)
        elif isinstance(event, Result):
            self.close()
            if event.message:
                self.console.print(event.message, highlight=False)

    def _progress(self, event: Progress) -> None:
        if self.bars is None:
            self.bars = Bars(console=self.console, transient=False)
            self.bars.start()
        # A unit whose text carries a figure ("epochs (val ...)") keeps one bar.
        key = (event.step, event.what.split(" (")[0])
        if key not in self.tasks:
            self.tasks[key] = self.bars.add_task(event.what, total=event.total)
        self.bars.update(
            self.tasks[key], completed=event.done, total=event.total, description=event.what
        )

    def close(self) -> None:
        if self.bars is not None:
            self.bars.stop()
            self.bars, self.tasks = None, {}


class JsonEvents:
    """One JSON line per event on stdout; the loop's per-frame events are left out."""

    def __call__(self, event: Event) -> None:
        if isinstance(event, Loop):
            return
        sys.stdout.write(to_json_line(event) + "\n")
        sys.stdout.flush()

    def close(self) -> None:
        pass


class Settings:
    """What the top-level options chose (`camservo --events json ...`); set afresh by
    every run of the CLI (`use_settings`)."""

    events: EventsFormat = "rich"
    quiet: bool = False  # --quiet: no progress bars
    json: bool = False  # --json: one summary object on stdout at the end
    verbose: bool = False  # --verbose: an internal error prints its traceback


def use_settings(events: EventsFormat, quiet: bool, json: bool, verbose: bool) -> None:
    Settings.events, Settings.quiet, Settings.json, Settings.verbose = events, quiet, json, verbose
    console.stderr = json  # rich reads it on every print
    results.clear()


_made: list[RichEvents | JsonEvents] = []
results: list[Result] = []  # what the command's steps reported, in order


def make_sink(shown_on: Console | None = None) -> EventSink:
    """The sink a command hands its step: events shown as the settings say, results kept."""
    if Settings.events == "json":
        shown: RichEvents | JsonEvents = JsonEvents()
    else:
        shown = RichEvents(shown_on or console, bars=not Settings.quiet)
    _made.append(shown)

    def sink(event: Event) -> None:
        if isinstance(event, Result):
            results.append(event)
        shown(event)

    return sink


def report(result: Result) -> None:
    """A command that prints its own lines keeps its result for --json this way."""
    results.append(result)


def close_sinks() -> None:
    """Stop any progress bar still drawn (a step that ended in an error leaves one)."""
    while _made:
        _made.pop().close()

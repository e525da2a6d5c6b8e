"""How the CLI shows a step's events: rich on a terminal, or JSON lines (`--events json`)
for a parent process (the operator's page runs labelling and training this way)."""

from __future__ import annotations

import sys
from typing import Literal

from rich.console import Console
from rich.progress import Progress as Bars
from rich.progress import TaskID

from camservo.events import Event, Loop, Message, Progress, Result, to_json_line

EventsFormat = Literal["rich", "json"]


class RichEvents:
    """Progress as bars (one per step and unit), messages and results as lines."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.bars: Bars | None = None
        self.tasks: dict[tuple[str, str], TaskID] = {}

    def __call__(self, event: Event) -> None:
        if isinstance(event, Progress):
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
    """What the top-level options chose (`camservo --events json ...`)."""

    events: EventsFormat = "rich"


_made: list[RichEvents | JsonEvents] = []


def make_sink(console: Console) -> RichEvents | JsonEvents:
    sink = JsonEvents() if Settings.events == "json" else RichEvents(console)
    _made.append(sink)
    return sink


def close_sinks() -> None:
    """Stop any progress bar still drawn (a step that ended in an error leaves one)."""
    while _made:
        _made.pop().close()

"""Ctrl-C, SIGTERM and SIGHUP as a request to stop, for commands that move a robot.

A KeyboardInterrupt can land in the middle of writing a message or sending a command;
a loop that drives a robot or writes a recording should instead finish its step, stop
the robot and close its files. `stop_on_signals` gives such a loop a StopRequest that
these signals set (a second Ctrl-C still interrupts at once); `stopping()` tells code
that waits on a person inside such a loop (the console operator) that it must not wait
on.

Outside those loops, `interrupt_on_signals` (the CLI's main holds it) makes SIGTERM and
SIGHUP act as Ctrl-C does, raising KeyboardInterrupt: every `with` and `finally` on the
way out runs (a robot link sends zero, a child simulator ends), where the default action
of these signals would end the process on the spot with the robot still commanded.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType

# SIGHUP: the terminal or the ssh session that ran the command went away.
STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


Handler = Callable[[int, FrameType | None], None]


class StopRequest:
    def __init__(self) -> None:
        self._event = threading.Event()

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def request(self) -> None:
        self._event.set()


_active: list[StopRequest] = []


def stopping() -> bool:
    """A stop signal arrived inside the `stop_on_signals` blocks now running."""
    return any(stop.requested for stop in _active)


@contextlib.contextmanager
def _handlers(handle: Handler, signals: tuple[int, ...]) -> Iterator[None]:
    previous = {sig: signal.signal(sig, handle) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """Within the block, SIGINT, SIGTERM and SIGHUP set the returned StopRequest.

    Outside the main thread signals cannot be caught; the request then only stops the
    loop when set by other code.
    """
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handle(signum: int, frame: FrameType | None) -> None:
        if stop.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        stop.request()

    _active.append(stop)
    try:
        with _handlers(handle, STOP_SIGNALS):
            yield stop
    finally:
        _active.remove(stop)


@contextlib.contextmanager
def interrupt_on_signals() -> Iterator[None]:
    """Within the block, the first SIGTERM or SIGHUP raises KeyboardInterrupt, as Ctrl-C
    does; later ones are ignored so that they cannot cut the cleanup short."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raised = False

    def handle(signum: int, frame: FrameType | None) -> None:
        nonlocal raised
        if not raised:
            raised = True
            raise KeyboardInterrupt

    with _handlers(handle, tuple(s for s in STOP_SIGNALS if s != signal.SIGINT)):
        yield

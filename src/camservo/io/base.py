"""The two interfaces to the world: where frames come from and where commands go.

The simulator implements both (camservo.sim); real cameras and ROS 2 robots are sibling
implementations. Both are context managers, so a `with` block always releases the camera
and always stops the robot, on an exception and on Ctrl-C too.
"""

from __future__ import annotations

import abc
import logging
import time
from collections.abc import Callable, Iterator
from types import TracebackType
from typing import Self

from camservo.types import STOP, Frame, Twist

# The recordings' frames are JPEG at this quality, and the networks train on them.
RECORDING_JPEG_QUALITY = 90

PublishListener = Callable[[int, Twist, str], None]
"""Told of each command a RobotLink publishes: (stamp_ns, twist, why). stamp_ns is the
ROS time of the publish on the link's clock (see RobotLink.sim_time); why is "send" (the
loop's command), "repeat" (the link re-sending it), "watchdog" (zero because the loop went
quiet) or "stop"."""

_log = logging.getLogger(__name__)


class ClosedOnExit:
    """`with x:` calls x.close() on the way out, on an exception and on Ctrl-C too."""

    def close(self) -> None:
        """Release what this holds."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class FrameSource(ClosedOnExit, abc.ABC):
    """Yields timestamped frames; a live source hands out its newest, never a stale queue."""

    # Whether this source can hand out one picture again as a new frame (a stream stuck
    # upstream): the loops then stop a robot told to move whose picture never changes
    # (camservo.stall.FrozenPictureWatch). A renderer draws every frame anew.
    repeats_pictures: bool = False

    @abc.abstractmethod
    def read(self) -> Frame:
        """Block until the next frame and return it; raise StopIteration when the source ends."""

    def read_within(self, timeout_s: float) -> Frame | None:
        """The next frame, or None when none comes within timeout_s (a live source that
        stalls); the control loop stops the robot instead of blocking on a dead stream.
        Raises StopIteration when the source ends."""
        return self.read()

    def now_s(self) -> float:
        """Now, on the clock that stamps this source's frames."""
        return time.monotonic()

    def write_extras(self, recorder) -> None:
        """Record what this source knows of its last frame beyond the picture (a
        `camservo.io.recording.Recorder`); the simulator adds its ground truth there, for
        evaluation. Nothing for a real camera."""

    def __iter__(self) -> Iterator[Frame]:
        while True:
            try:
                yield self.read()
            except StopIteration:
                return


class RobotLink(ClosedOnExit, abc.ABC):
    """Takes velocity commands for one robot. `send` returns the command really sent.

    A link calls `published_listener` (when set, e.g. by a Recorder's owner) with every
    command it publishes, its own repeats and zeros included (`_report_published`).
    """

    published_listener: PublishListener | None = None
    # The clock of the stamps a link reports: the wall clock (ns since 1970), or, for the
    # simulator's link, the sim clock its camera stamps frames on.
    sim_time: bool = False

    def _report_published(self, stamp_ns: int, twist: Twist, why: str) -> None:
        """Tell the listener of one published command. Its failure never stops the link
        (a full disk must not keep a robot from being told zero): it is logged."""
        listener = self.published_listener
        if listener is None:
            return
        try:
            listener(stamp_ns, twist, why)
        except Exception as exc:
            _log.warning("the published-command listener failed: %s", exc)

    @abc.abstractmethod
    def send(self, twist: Twist) -> Twist:
        """Send one command; return what was actually sent after the link's own limits."""

    def stop(self) -> Twist:
        """Command zero velocity at once."""
        return self.send(STOP)

    @property
    def reachable(self) -> bool:
        """Whether anything receives the commands now. A link that cannot tell says yes;
        one that can (Zenoh: a subscriber matches the key) lets the loops stop counting
        undelivered commands as motion while the robot is cut off."""
        return True

    def close(self) -> None:
        """Stop the robot and release the link. Safe to call more than once."""
        self.stop()

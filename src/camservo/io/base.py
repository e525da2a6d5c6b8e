"""The two interfaces to the world: where frames come from and where commands go.

The simulator implements both (camservo.sim); real cameras and ROS 2 robots are sibling
implementations. Both are context managers, so a `with` block always releases the camera
and always stops the robot, on an exception and on Ctrl-C too.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator
from types import TracebackType
from typing import Self

from camservo.types import STOP, Frame, Twist


class FrameSource(abc.ABC):
    """Yields timestamped frames, newest first-come: a consumer never sees a stale queue."""

    @abc.abstractmethod
    def read(self) -> Frame:
        """Block until the next frame and return it; raise StopIteration when the source ends."""

    def close(self) -> None:  # noqa: B027 - optional for sources with nothing to release
        """Release the device or stream."""

    def __iter__(self) -> Iterator[Frame]:
        while True:
            try:
                yield self.read()
            except StopIteration:
                return

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class RobotLink(abc.ABC):
    """Takes velocity commands for one robot. `send` returns the command really sent."""

    @abc.abstractmethod
    def send(self, twist: Twist) -> Twist:
        """Send one command; return what was actually sent after the link's own limits."""

    def stop(self) -> Twist:
        """Command zero velocity at once."""
        return self.send(STOP)

    def close(self) -> None:
        """Stop the robot and release the link. Safe to call more than once."""
        self.stop()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

"""The one place that imports PyBullet, with its C-level chatter silenced.

PyBullet prints its build time on import and warnings for every URDF it parses, straight
to the process's stdout and stderr file descriptors, which Python cannot capture. They
would garble the CLI's output, so they are sent to /dev/null around those calls.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_fds() -> Iterator[None]:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with quiet_fds():
    import pybullet as pb
    import pybullet_data

__all__ = ["pb", "pybullet_data", "quiet_fds"]

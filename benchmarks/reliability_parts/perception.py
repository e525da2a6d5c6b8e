"""The gui's perception for the soak (`camservo gui --perception
benchmarks.reliability_parts.perception:stallable`): the deployment's own, which stalls
while the flag file named by $RELIABILITY_STALL_FLAG exists, as a perception stuck in a
slow inference or a hung driver would."""

from __future__ import annotations

import os
import time
from pathlib import Path

from camservo.deployment import Deployment
from camservo.perception.load import load_perception
from camservo.perception.pose import Perception
from camservo.types import Frame, RobotPose

FLAG_ENV = "RELIABILITY_STALL_FLAG"
POLL_S = 0.01


class StallablePerception:
    """inner's poses; observe blocks while the flag file exists."""

    def __init__(self, inner: Perception, flag: Path | None) -> None:
        self.inner, self.flag = inner, flag

    def reset(self) -> None:
        self.inner.reset()

    def observe(self, frame: Frame) -> RobotPose | None:
        while self.flag is not None and self.flag.exists():
            time.sleep(POLL_S)
        return self.inner.observe(frame)


def stallable(deploy: Deployment) -> StallablePerception:
    flag = os.environ.get(FLAG_ENV)
    point = deploy.load_config().follow.point
    return StallablePerception(load_perception(deploy, point), Path(flag) if flag else None)

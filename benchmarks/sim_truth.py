"""The simulator's ground truth as `camservo sim serve` publishes it, and a perception
that reads it: a perfect eye for tests and benchmarks of what lies after perception
(the page's follow step, the robot link's wire formats) without training a detector and
a heading network. Evaluation code only: the library never reads ground truth.
"""

import json
import threading
import time

from camservo.io.zenoh_link import ZenohConfig, open_session
from camservo.types import Box, RobotPose


class SimTruth:
    """The simulator's truth as it is published, with the arrival time of each."""

    def __init__(self, endpoint: str) -> None:
        self.session = open_session(ZenohConfig(connect=[endpoint], listen=[]))
        self.lock = threading.Lock()
        self.samples: list[tuple[float, dict]] = []
        self.sub = self.session.declare_subscriber("camservo/sim/truth", self._on_sample)

    def _on_sample(self, sample) -> None:
        with self.lock:
            self.samples.append((time.monotonic(), json.loads(sample.payload.to_bytes())))

    def latest(self) -> dict | None:
        with self.lock:
            return self.samples[-1][1] if self.samples else None

    def since(self, t_s: float) -> list[dict]:
        with self.lock:
            return [d for t, d in self.samples if t >= t_s]

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


class TruthPerception:
    """RobotPose from the newest true box and image heading (a perfect eye)."""

    def __init__(self, truth: SimTruth) -> None:
        self.truth = truth

    def reset(self) -> None:
        pass

    def observe(self, frame):
        d = self.truth.latest()
        if d is None or d["box_xyxy_px"] is None:
            return None
        box = Box.from_xyxy(d["box_xyxy_px"])
        u, v = box.centre_px
        return RobotPose(u, v, d["phi_image_rad"], box, frame.t_s, 1.0, 1.0)

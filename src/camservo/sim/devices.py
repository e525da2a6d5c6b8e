"""The simulator behind the world interfaces: a camera (FrameSource) and a robot (RobotLink).

Ground truth of each captured frame is kept on the camera, under a name that says what it
is, for evaluation code; nothing that trains or controls may read it.
"""

from __future__ import annotations

from camservo.io.base import FrameSource, RobotLink
from camservo.sim.world import Simulation
from camservo.truth import GroundTruth
from camservo.types import STOP, Frame, Twist


class SimCamera(FrameSource):
    def __init__(self, sim: Simulation, max_frames: int | None = None) -> None:
        self.sim = sim
        self.max_frames = max_frames
        self._count = 0
        self.last_truth_for_evaluation: GroundTruth | None = None

    def read(self) -> Frame:
        if self.max_frames is not None and self._count >= self.max_frames:
            raise StopIteration
        index, render = self.sim.capture()
        self._count += 1
        self.last_truth_for_evaluation = render.truth
        return Frame(render.image_bgr, self.sim.t_s, index)

    def now_s(self) -> float:
        return self.sim.now_s()


class SimRobot(RobotLink):
    """Commands go to the simulated robot; `last_sent` is what it was really given."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.last_sent: Twist = STOP

    def send(self, twist: Twist) -> Twist:
        self.last_sent = self.sim.command(twist)
        return self.last_sent

"""The simulator behind the world interfaces: a camera (FrameSource), a robot (RobotLink)
and, in `camservo.sim.operator`, the person who runs the steps.

Ground truth of each captured frame is kept on the camera, under a name that says what it
is, and goes into recordings on its own topic, for evaluation; nothing that trains or
controls may read it.
"""

from __future__ import annotations

from camservo.io.base import FrameSource, RobotLink
from camservo.io.devices import Devices, Operator
from camservo.sim.config import SimConfig
from camservo.sim.operator import SimOperator
from camservo.sim.world import Simulation
from camservo.truth import GroundTruth
from camservo.types import STOP, Frame, Twist


class SimCamera(FrameSource):
    def __init__(self, sim: Simulation, max_frames: int | None = None) -> None:
        self.sim = sim
        self.max_frames = max_frames
        self._count = 0
        self.last_truth_for_evaluation: GroundTruth | None = None
        # Every robot's, by name, the first's included (sim.others).
        self.last_truths_for_evaluation: dict[str, GroundTruth] = {}
        # Set to a list, it collects the truth of every frame captured from then on.
        self.truth_log_for_evaluation: list[GroundTruth] | None = None

    def read(self) -> Frame:
        if self.max_frames is not None and self._count >= self.max_frames:
            raise StopIteration
        index, render = self.sim.capture()
        self._count += 1
        self.last_truth_for_evaluation = render.truth
        self.last_truths_for_evaluation = render.truths
        if self.truth_log_for_evaluation is not None:
            self.truth_log_for_evaluation.append(render.truth)
        return Frame(render.image_bgr, self.sim.t_s, index)

    def now_s(self) -> float:
        return self.sim.now_s()

    def write_extras(self, recorder) -> None:
        if self.last_truth_for_evaluation is not None:
            recorder.write_truth(self.last_truth_for_evaluation)


class SimRobot(RobotLink):
    """Commands go to one simulated robot (by name; the first without one); `last_sent`
    is what it was really given. It has no wire to repeat on: it reports each command
    once, stamped with sim time."""

    sim_time = True

    def __init__(self, sim: Simulation, name: str | None = None) -> None:
        self.sim = sim
        self.name = sim.body(name).name  # an unknown name fails here, in one line
        self.last_sent: Twist = STOP

    def send(self, twist: Twist, why: str = "send") -> Twist:
        self.last_sent = self.sim.command(twist, self.name)
        self._report_published(round(self.sim.now_s() * 1e9), self.last_sent, why)
        return self.last_sent

    def stop(self) -> Twist:
        return self.send(STOP, "stop")


class SimDevices(Devices):
    """The in-process simulator's camera, robot and operator; closing ends the simulator."""

    def __init__(self, sim: Simulation, camera: SimCamera, operator: Operator) -> None:
        first, *rest = sim.robot_names
        others = {name: SimRobot(sim, name) for name in rest}
        super().__init__(camera, SimRobot(sim, first), operator, first, others)
        self.sim = sim

    def close(self) -> None:
        try:
            super().close()
        finally:
            self.sim.close()


def open_sim_devices(config: SimConfig, **operator: object) -> SimDevices:
    """A new simulation and its devices, with the simulated person of
    `camservo.sim.operator` as the operator (`operator`: its settings)."""
    sim = Simulation(config)
    try:
        camera = SimCamera(sim)
        return SimDevices(sim, camera, SimOperator(sim, camera, **operator))
    except BaseException:
        sim.close()
        raise

"""Several robots wandering in one geofence at once, and the fleet loop's frozen-picture
check, on a perfect eye (the simulator's true boxes, test code)."""

import math

import pytest

from camservo.control.config import SafetyConfig
from camservo.fleet.config import FleetConfig
from camservo.fleet.run import FleetRobot, run_fleet
from camservo.fleet.tasks import WanderTask
from camservo.io.base import FrameSource
from camservo.sim.config import CameraConfig, OtherRobotConfig
from camservo.sim.devices import SimCamera, SimRobot
from camservo.sim.operator import drive_area_geofence
from camservo.spin.schema import RotationCalibration
from camservo.types import STOP, Frame
from camservo.wander.controller import WanderConfig, WanderController
from fleetkit import TruthLook

FPS = 10.0
# The turtlebot2's open-loop turn model, as its spins measure it in the simulator.
ROTATION = RotationCalibration(
    commanded_omega_radps=1.0,
    s_per_rad=1.0,
    s_per_rad_std=0.0,
    effective_omega_radps=1.0,
    per_spin_s_per_rad=[1.0],
)


def three_robots(make_sim):
    others = [
        OtherRobotConfig(name="robot2", start_xy_m=(2.5, 5.0), start_yaw_deg=180.0),
        OtherRobotConfig(name="robot3", start_xy_m=(4.5, 2.8), start_yaw_deg=-90.0),
    ]
    return make_sim(
        room="office_1",
        actors=False,
        camera=CameraConfig(width_px=320, height_px=240, fps=FPS),
        start_xy_m=(4.5, 5.0),
        start_yaw_deg=0.0,
        others=others,
    )


def wanderers(sim, duration_s, links=None):
    fence = drive_area_geofence(sim.room, sim.camera)
    links = links or {n: SimRobot(sim, n) for n in sim.robot_names}
    keep = FleetConfig().separation.keep_sizes
    return [
        FleetRobot(
            name,
            links[name],
            WanderTask(
                WanderController(fence, ROTATION, WanderConfig(seed=k)),
                duration_s,
                SafetyConfig(),
                keep,
            ),
        )
        for k, name in enumerate(sim.robot_names)
    ]


@pytest.mark.slow
def test_three_robots_wander_together_inside_the_fence_and_apart(make_sim):
    sim = three_robots(make_sim)
    eye = SimCamera(sim)
    robots = wanderers(sim, 60.0)
    x_lo, y_lo, x_hi, y_hi = sim.room.drive_area
    closest, outside, wrong = [math.inf], [0.0], [0]
    travel_m, last = dict.fromkeys(sim.robot_names, 0.0), {}

    def watch(step):
        states = [sim.body(n).state for n in sim.robot_names]
        for name, s in zip(sim.robot_names, states, strict=True):
            if name in last:
                travel_m[name] += math.hypot(s.x_m - last[name][0], s.y_m - last[name][1])
            last[name] = (s.x_m, s.y_m)
        for i, a in enumerate(states):
            outside[0] = max(outside[0], x_lo - a.x_m, a.x_m - x_hi, y_lo - a.y_m, a.y_m - y_hi)
            for b in states[i + 1 :]:
                closest[0] = min(closest[0], math.hypot(a.x_m - b.x_m, a.y_m - b.y_m))
        truths = eye.last_truths_for_evaluation
        for name, pose in step.poses.items():
            if pose is not None and not step.commands[name].is_zero:
                wrong[0] += pose.box.iou(truths[name].box) < 0.5

    summary = run_fleet(eye, robots, TruthLook(eye), FleetConfig(), SafetyConfig(), 90.0, watch)
    assert summary.completed, summary
    assert summary.identifications == 3
    assert wrong[0] == 0
    assert closest[0] > 0.35  # the turtlebot2's size: they never touched
    assert outside[0] < 0.35  # the drive area, a little wider than the fence
    assert all(m > 3.0 for m in travel_m.values()), travel_m  # each of them wandered
    assert all(robot.link.last_sent == STOP for robot in robots)


class Frozen(FrameSource):
    """A stream stuck upstream: the first picture again and again, on fresh stamps."""

    repeats_pictures = True

    def __init__(self, inner):
        self.inner, self.first = inner, None
        self.last_truths_for_evaluation = None

    def read(self):
        frame = self.inner.read()
        self.last_truths_for_evaluation = self.inner.last_truths_for_evaluation
        if self.first is None and frame.index >= 40:  # after identification
            self.first = frame
        if self.first is None:
            return frame
        return Frame(self.first.image_bgr, frame.t_s, frame.index)

    def now_s(self):
        return self.inner.now_s()


@pytest.mark.slow
def test_a_frozen_picture_stops_every_robot(make_sim):
    sim = three_robots(make_sim)
    eye = Frozen(SimCamera(sim))
    robots = wanderers(sim, 600.0)
    reasons = []
    summary = run_fleet(
        eye, robots, TruthLook(eye), FleetConfig(), SafetyConfig(give_up_s=4.0), 60.0,
        lambda step: reasons.append(step.reasons),
    )  # fmt: skip
    assert not summary.completed
    assert summary.fault is not None and "frozen picture" in summary.fault
    assert all(r.startswith("frozen picture") for r in reasons[-1].values())
    assert all(robot.link.last_sent == STOP for robot in robots)

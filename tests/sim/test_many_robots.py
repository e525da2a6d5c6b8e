"""Several robots in one simulated room: each its own body, commands, truth and key."""

import json
import math
import threading
import time

import numpy as np
import pytest

from camservo.errors import CamservoError
from camservo.interrupt import StopRequest
from camservo.io.ros2 import twist_to_cdr
from camservo.io.zenoh_link import ZenohConfig, open_session
from camservo.sim.config import CameraConfig, OtherRobotConfig, SimConfig
from camservo.sim.devices import SimRobot
from camservo.sim.serve import ServeConfig, serve
from camservo.types import Twist
from netutil import free_port

CAMERA = CameraConfig(width_px=320, height_px=240, fps=10)
ROBOT2 = OtherRobotConfig(name="robot2", robot="minibot", start_xy_m=(2.0, 4.0), start_yaw_deg=0)


def two_robots(make_sim, **kwargs):
    kwargs = {"others": [ROBOT2], "start_xy_m": (4.5, 4.0), "start_yaw_deg": 90.0, **kwargs}
    return make_sim(room="office_1", actors=False, camera=CAMERA, **kwargs)


def drive(sim, seconds, **commands):
    for name, twist in commands.items():
        sim.command(twist, name)
    for _ in range(round(seconds * sim.config.camera.fps)):
        sim.capture()


def projected(sim, name):
    s = sim.body(name).state
    uv, _ = sim.camera.project(np.array([[s.x_m, s.y_m, 0.0]]))
    return uv[0]


def test_each_robot_moves_on_its_own_commands_only(make_sim):
    sim = two_robots(make_sim)
    assert sim.robot_names == ["robot1", "robot2"]
    drive(sim, 2.0, robot2=Twist(0.3, 0.0))
    one, two = sim.body("robot1").state, sim.body("robot2").state
    assert (one.x_m, one.y_m) == pytest.approx((4.5, 4.0))
    assert two.x_m > 2.3 and two.y_m == pytest.approx(4.0, abs=0.05)
    link = SimRobot(sim, "robot1")
    link.send(Twist(0.0, 1.0))
    drive(sim, 1.0)
    assert sim.body("robot1").state.yaw_rad != pytest.approx(math.radians(90.0), abs=0.3)


def test_the_truth_names_each_robots_own_box(make_sim):
    sim = two_robots(make_sim)
    _, render = sim.capture()
    assert set(render.truths) == {"robot1", "robot2"}
    assert render.truth is render.truths["robot1"]
    for name, truth in render.truths.items():
        u, v = projected(sim, name)
        box = truth.box
        assert box.u1 <= u <= box.u2 and box.v1 <= v <= box.v2, name
        assert truth.visible_fraction > 0.8
    # The minibot is half the turtlebot2's size: its box is the smaller one.
    assert render.truths["robot2"].box.area_px2 < render.truths["robot1"].box.area_px2


@pytest.mark.slow
def test_the_first_robot_is_what_it_was_alone(make_sim):
    """The seeded streams of one robot alone stay its own when others join."""
    alone = two_robots(make_sim, others=[])
    with_others = two_robots(make_sim)
    for sim in (alone, with_others):
        drive(sim, 3.0, robot1=Twist(0.3, 0.5))
    a, b = alone.state, with_others.state
    assert (a.x_m, a.y_m, a.yaw_rad) == (b.x_m, b.y_m, b.yaw_rad)


@pytest.mark.slow
def test_a_robot_driven_into_another_stops_at_its_bumper(make_sim):
    sim = two_robots(make_sim, start_yaw_deg=180.0)  # robot1 faces robot2, 2.5 m away
    closest = []
    for _ in range(12):
        drive(sim, 1.0, robot1=Twist(0.5, 0.0))
        closest.append(sim.closest_gap_m())
    assert min(closest) > -0.05  # it stopped at the other's footprint, not through it
    assert closest[-1] < 0.05  # and stands against it
    assert sim.body("robot2").state.x_m == pytest.approx(2.0, abs=0.02)  # not pushed


def test_robots_that_would_stand_on_each_other_are_one_line(make_sim):
    near = OtherRobotConfig(name="robot2", start_xy_m=(4.6, 4.0))
    with pytest.raises(CamservoError, match=r"robot robot2 .* stands on robot robot1"):
        two_robots(make_sim, others=[near])


@pytest.mark.parametrize(
    ("others", "problem"),
    [
        ([{"name": "robot1", "start_xy_m": [2, 2]}], "each needs its own name; robot1 twice"),
        (
            [
                {"name": "a", "start_xy_m": [2, 2], "key": "k"},
                {"name": "b", "start_xy_m": [3, 3], "key": "k"},
            ],
            "each needs its own key; k twice",
        ),
        ([{"name": "robot2", "start_xy_m": [0.1, 2]}], r"others\[0\] \(robot2\): start_xy_m"),
        ([{"name": "robot2", "start_xy_m": [2, 2], "robot": "tank"}], "neither a built-in"),
        ([{"name": f"r{i}", "start_xy_m": [1 + i, 2]} for i in range(4)], "at most 3"),
    ],
)
def test_bad_robot_lists_are_refused_with_the_reason(others, problem):
    with pytest.raises(ValueError, match=problem):
        SimConfig.model_validate({"others": others})


def test_an_unknown_robot_name_is_one_line(make_sim):
    sim = two_robots(make_sim)
    with pytest.raises(CamservoError, match="no robot named 'robot9'; robots: robot1, robot2"):
        SimRobot(sim, "robot9")


def test_a_robot_key_that_is_no_zenoh_key_is_one_line_before_serving():
    sim_cfg = SimConfig(others=[{"name": "robot2", "start_xy_m": (2, 2), "key": "robot2/*"}])
    with pytest.raises(CamservoError, match=r"robot robot2's key 'robot2/\*': .*no wildcards"):
        serve(sim_cfg, ServeConfig(port=0), StopRequest())


@pytest.mark.slow
def test_sim_serve_gives_each_robot_its_own_key():
    port = free_port()
    sim_cfg = SimConfig(
        room="office_1",
        actors=False,
        camera=CameraConfig(width_px=160, height_px=120, fps=10),
        start_xy_m=(4.5, 4.0),
        start_yaw_deg=90.0,
        others=[ROBOT2],
    )
    cfg = ServeConfig(port=0, zenoh=ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    stop, ready = StopRequest(), threading.Event()
    server = threading.Thread(target=serve, args=(sim_cfg, cfg, stop, lambda url: ready.set()))
    server.start()
    session = open_session(ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
    truths, lock = [], threading.Lock()

    def on_truth(sample):
        with lock:
            truths.append(json.loads(sample.payload.to_bytes()))

    try:
        sub = session.declare_subscriber(cfg.truth_key, on_truth)
        assert ready.wait(60)
        pub = session.declare_publisher("robot2/cmd_vel")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            pub.put(twist_to_cdr(Twist(0.4, 0.0)))
            time.sleep(0.05)
        with lock:
            first, last = truths[0], truths[-1]
        robots = {r["name"]: r for r in last["robots"]}
        assert set(robots) == {"robot1", "robot2"}
        assert robots["robot2"]["x_m"] - first["robots"][1]["x_m"] > 0.3
        assert (last["x_m"], last["y_m"]) == pytest.approx((4.5, 4.0))  # robot1 stood still
        assert robots["robot1"]["x_m"] == last["x_m"]
        sub.undeclare()
    finally:
        stop.request()
        server.join(30)
        session.close()

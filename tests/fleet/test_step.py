"""`follow` with a path per robot: the deployment's robot list, one link per robot, and
the step function the CLI calls (on a perfect eye: the simulator's truth, test code)."""

import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from camservo.cli.deploy import robot_paths
from camservo.deploy.devices import open_devices, open_real
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.errors import CamservoError
from camservo.fleet.step import FleetFollowOptions, follow_fleet
from camservo.io.camera import CameraConfig
from camservo.io.devices import DevicesConfig, RobotEntry, TimedOperator
from camservo.io.recording import Recording
from camservo.io.ros2 import cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, open_session
from camservo.sim.config import CameraConfig as SimCameraConfig
from camservo.sim.config import OtherRobotConfig, SimConfig
from camservo.types import STOP, Twist
from fleetkit import TruthLook, truth_path
from netutil import free_port

TRACKS = {"robot1": [(2.6, 3.0), (4.4, 3.0)], "robot2": [(3.5, 4.6), (3.5, 2.4)]}


def sim_cfg():
    return SimConfig(
        room="office_1",
        actors=False,
        camera=SimCameraConfig(width_px=320, height_px=240, fps=10),
        others=[OtherRobotConfig(name="robot2", start_xy_m=(2.6, 4.8))],
    )


def test_a_robot_list_names_each_robot_once():
    robots = [RobotEntry(name="a", key="a/cmd_vel"), RobotEntry(name="a", key="b/cmd_vel")]
    with pytest.raises(ValidationError, match="robots: name 'a' is listed twice"):
        DevicesConfig(robots=robots)
    robots = [RobotEntry(name="a", key="x/cmd_vel"), RobotEntry(name="b", key="x/cmd_vel")]
    with pytest.raises(ValidationError, match="robots: key 'x/cmd_vel' is listed twice"):
        DevicesConfig(robots=robots)
    with pytest.raises(ValidationError, match="key"):
        RobotEntry(name="a", key="/cmd_vel")


def test_path_options_are_name_equals_file_or_a_name_for_its_drawn_path(tmp_path):
    deploy = open_deployment(tmp_path / "d", create=True)
    assert robot_paths(["robot1=a.json", "robot2=b/c.json", "robot3"], deploy) == {
        "robot1": Path("a.json"),
        "robot2": Path("b/c.json"),
        "robot3": tmp_path / "d" / "follow" / "paths" / "robot3.json",
    }
    for bad, says in (
        (["a.json"], "give NAME=FILE"),
        (["=a.json"], "give NAME=FILE"),
        (["r=a", "r=b"], "two paths"),
        (["r", "r=b"], "two paths"),
    ):
        with pytest.raises(CamservoError, match=says):
            robot_paths(bad, deploy)


def test_the_simulator_opens_a_link_per_robot_and_refuses_a_list_that_is_not_its_own():
    cfg = DeploymentConfig(sim=sim_cfg())
    with open_devices(cfg) as devices:
        assert list(devices.links) == ["robot1", "robot2"]
        assert devices.links["robot2"].name == "robot2"
        assert devices.models == {"robot1": "turtlebot2", "robot2": "turtlebot2"}
    minibot = sim_cfg().model_copy(
        update={"others": [OtherRobotConfig(name="robot2", robot="minibot", start_xy_m=(2.6, 4.8))]}
    )
    with open_devices(DeploymentConfig(sim=minibot)) as devices:
        assert devices.models == {"robot1": "turtlebot2", "robot2": "minibot"}
    wrong = DevicesConfig(robots=[RobotEntry(name="robotA", key="robotA/cmd_vel")])
    with pytest.raises(CamservoError, match=r"devices.robots names \['robotA'\]"):
        open_devices(cfg.model_copy(update={"devices": wrong}))


def test_a_real_camera_and_one_zenoh_link_per_robot_on_its_own_key(tmp_path):
    video = tmp_path / "v.mp4"
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (64, 48))
    for i in range(5):
        out.write(np.full((48, 64, 3), 10 * i, np.uint8))
    out.release()
    port = free_port()
    robot_side = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    got = {"r1": [], "r2": []}
    for name in got:
        robot_side.declare_subscriber(
            f"{name}/cmd_vel",
            lambda sample, n=name: got[n].append(
                cdr_to_twist(sample.payload.to_bytes(), "TwistStamped")
            ),
        )
    try:
        link = ZenohLinkConfig(zenoh=ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
        robots = [RobotEntry(name="r1", key="r1/cmd_vel"), RobotEntry(name="r2", key="r2/cmd_vel")]
        camera = CameraConfig(source=str(video), realtime_file=False)
        with open_real(camera, link, TimedOperator(1.0), robots) as devices:
            assert list(devices.links) == ["r1", "r2"]
            assert [k.cfg.key for k in devices.links.values()] == ["r1/cmd_vel", "r2/cmd_vel"]
            assert devices.links["r2"].session is devices.robot.session  # one session
            devices.links["r2"].send(Twist(0.1, 0.0))
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and not (got["r1"] and len(got["r2"]) >= 2):
            time.sleep(0.02)
        assert got["r1"][-1] == STOP  # each robot on its own key, each stopped on close
        assert got["r2"][0].v_mps == pytest.approx(0.1) and got["r2"][-1] == STOP
    finally:
        robot_side.close()


@pytest.mark.slow
def test_follow_with_a_path_per_robot_brings_each_to_its_last_corner(tmp_path):
    cfg = DeploymentConfig(sim=sim_cfg())
    deploy = open_deployment(tmp_path / "d", create=True)
    with open_devices(cfg) as devices:
        sim, eye = devices.sim, devices.camera
        paths = {n: truth_path(sim, eye, n, c) for n, c in TRACKS.items()}
        for name, ((x0, y0), (x1, y1)) in TRACKS.items():
            sim.place_robot(x0, y0, math.atan2(y1 - y0, x1 - x0), name)
        summary = follow_fleet(deploy, devices, paths, FleetFollowOptions(), TruthLook(eye))
        assert summary.completed, summary
        assert sorted(summary.completed_robots) == ["robot1", "robot2"]
        for name, corners in TRACKS.items():
            s = sim.body(name).state
            assert math.hypot(s.x_m - corners[-1][0], s.y_m - corners[-1][1]) < 0.2
        assert all(link.last_sent == STOP for link in devices.links.values())
    recorded = deploy.follow_dir / "recording"
    with Recording(recorded) as rec:  # every robot's commands, as its link gave them
        assert len(rec) == summary.frames and len(rec.truths()) == len(rec)
        for name in TRACKS:
            assert [p.twist for p in rec.published_commands(name)][-1] == STOP
            assert max(tw.v_mps for _, tw in rec.commands(name)) > 0.1
            assert sum(box is not None for _, box, _ in rec.detections(name)) > 0.9 * len(rec)


def test_a_path_for_a_robot_that_is_not_there_is_one_line(tmp_path):
    cfg = DeploymentConfig(sim=sim_cfg())
    deploy = open_deployment(tmp_path / "d", create=True)
    with open_devices(cfg) as devices:
        path = truth_path(devices.sim, devices.camera, "robot1", TRACKS["robot1"])
        with pytest.raises(CamservoError, match=r"a path for 'robot9', but the robots are"):
            follow_fleet(deploy, devices, {"robot9": path}, FleetFollowOptions(), None)

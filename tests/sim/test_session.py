import dataclasses

import cv2
import numpy as np
import pytest

from camservo.config import load_config
from camservo.errors import CamservoError
from camservo.io.recording import Recording
from camservo.sim import session
from camservo.sim.camera import jpeg_roundtrip
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.devices import SimCamera, SimRobot
from camservo.sim.drive import make_drive
from camservo.sim.motion import UnicycleState
from camservo.sim.world import Simulation
from camservo.types import Twist

SMALL = SimConfig(camera=CameraConfig(width_px=96, height_px=72, fps=10))


def test_contact_sheet_has_every_room_and_robot(tmp_path):
    path = session.contact_sheet(tmp_path, SMALL)
    sheet = cv2.imread(str(path))
    w, h = session.CONTACT_TILE_WH
    assert sheet.shape == (2 * h, 5 * w, 3)
    assert len(list(tmp_path.glob("*_turtlebot2.png"))) == 5
    assert len(list(tmp_path.glob("*_husky.png"))) == 5
    assert load_config(tmp_path / "sim_config.yaml", SimConfig) == SMALL


def test_recording_reads_back_frame_for_frame(tmp_path):
    config = SMALL.model_copy(update={"seed": 4, "room": "office_2"})
    summary = session.record(config, 2.0, "random", tmp_path / "bag")
    assert summary.frames == 20 and not summary.interrupted
    # The same seed renders the same frames again; the bag holds their JPEGs.
    sim = Simulation(config)
    try:
        camera = SimCamera(sim, 20)
        robot = SimRobot(sim)
        script = make_drive("random", sim.room.drive_area, config.seed)
        expected = []
        for frame in camera:
            expected.append((frame, camera.last_truth_for_evaluation))
            robot.send(script(sim.t_s, sim.state))
    finally:
        sim.close()
    with Recording(tmp_path / "bag") as rec:
        assert len(rec) == 20
        truths = rec.truths()
        for i, (frame, truth) in enumerate(expected):
            got = rec.frame(i)
            assert got.t_s == pytest.approx(frame.t_s)
            # The bag holds JPEGs at quality 90: equal to encoding the same frame again.
            np.testing.assert_array_equal(got.image_bgr, jpeg_roundtrip(frame.image_bgr, 90))
            assert truths[i] == dataclasses.replace(truth, t_s=pytest.approx(truth.t_s))
        commands = rec.commands()
        assert commands[-1][1] == Twist(0.0, 0.0)  # the robot was stopped at the end


def test_record_refuses_to_overwrite(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(CamservoError, match="already exists"):
        session.record(SMALL, 1.0, "straight", tmp_path / "bag")


def test_robot_link_stops_the_robot_on_exit_and_on_error():
    sim = Simulation(SMALL)
    try:
        with pytest.raises(RuntimeError), SimRobot(sim) as robot:
            robot.send(Twist(0.5, 0.2))
            raise RuntimeError("fault in the control loop")
        assert robot.last_sent == Twist(0.0, 0.0)
        for _ in range(10):  # past the command latency and the velocity lag
            sim.capture()
        assert abs(sim.state.v_mps) < 0.05
    finally:
        sim.close()


def test_robot_link_returns_what_it_really_sent():
    sim = Simulation(SMALL)
    try:
        sent = SimRobot(sim).send(Twist(5.0, -9.0))
        assert sent == Twist(SMALL.motion.max_v_mps, -SMALL.motion.max_omega_radps)
    finally:
        sim.close()


def test_drive_file_segments_then_stop(tmp_path):
    plan = tmp_path / "drive.yaml"
    plan.write_text(
        "segments:\n  - {v_mps: 0.3, seconds: 1}\n  - {omega_radps: 1.0, seconds: 0.5}\n"
    )
    drive = make_drive(str(plan), (0, 0, 1, 1), 0)
    state = UnicycleState(0.0, 0.0, 0.0)
    assert drive(0.5, state) == Twist(0.3, 0.0)
    assert drive(1.2, state) == Twist(0.0, 1.0)
    assert drive(2.0, state) == Twist(0.0, 0.0)


def test_bad_drive_file_is_one_line(tmp_path):
    plan = tmp_path / "drive.yaml"
    plan.write_text("segments:\n  - {v_mps: 0.3, seconds: -1}\n")
    with pytest.raises(CamservoError, match=r"drive.yaml.*segments.0.seconds"):
        make_drive(str(plan), (0, 0, 1, 1), 0)


@pytest.mark.parametrize("seconds", [0.0, -1.0, float("nan"), float("inf")])
def test_record_refuses_a_length_that_is_not_a_positive_finite_number(tmp_path, seconds):
    with pytest.raises(CamservoError, match="positive finite"):
        session.record(SimConfig(), seconds, "wander", tmp_path / "rec")

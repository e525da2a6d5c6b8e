"""A recording of several robots: each robot's commands, published commands and boxes
under its name, every robot named in each frame's annotations, read back by name."""

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from camservo.errors import CamservoError
from camservo.io import annotations as ann
from camservo.io.base import RobotLink
from camservo.io.fleet_recording import FleetRecorder
from camservo.io.recording import Recording
from camservo.types import Box, Frame, RobotPose, Twist


class Wire(RobotLink):
    """Publishes each command once, stamped in ns of the loop's clock (as the sim's)."""

    sim_time = True

    def __init__(self):
        self.t_s = 0.0

    def send(self, twist):
        self._report_published(round(self.t_s * 1e9), twist, "send")
        return twist


def pose(u, phi=0.5):
    return RobotPose(u, 50.0, phi, Box(u - 8, 42, u + 8, 58), 0.0, 0.8, 0.9)


def record(tmp_path, frames=4):
    links = {"robot1": Wire(), "robot2": Wire()}
    paths = {"robot1": [(10.0, 10.0), (60.0, 10.0)], "robot2": [(10.0, 90.0), (60.0, 90.0)]}
    out = tmp_path / "fleet"
    with FleetRecorder(out, links, paths, clock_s=lambda: 0.0) as rec:
        for k in range(frames):
            t_s = 0.1 * k
            rec.write_frame(Frame(np.full((100, 120, 3), 40 * k, np.uint8), t_s, k))
            poses = {"robot1": pose(20.0 + k), "robot2": None if k == 2 else pose(90.0 - k)}
            commands = {"robot1": Twist(0.1 * k, 0.0), "robot2": Twist(0.0, -0.2 * k)}
            for name, link in links.items():
                link.t_s = t_s
                link.send(commands[name])
            rec.write_robots(t_s, poses, commands)
    return out


def test_each_robots_commands_and_boxes_read_back_by_its_name(tmp_path):
    with Recording(record(tmp_path)) as rec:
        assert len(rec) == 4
        assert [tw.v_mps for _, tw in rec.commands("robot1")] == pytest.approx([0, 0.1, 0.2, 0.3])
        assert [tw.omega_radps for _, tw in rec.commands("robot2")] == pytest.approx(
            [0, -0.2, -0.4, -0.6]
        )
        boxes = [box for _, box, _ in rec.detections("robot2")]
        assert boxes[2] is None and boxes[3].xyxy_px == (79.0, 42.0, 95.0, 58.0)
        published = rec.published_commands("robot1")
        assert [p.twist.v_mps for p in published] == pytest.approx([0, 0.1, 0.2, 0.3])
        assert rec.commands() == [] and rec.detections() == []  # no one-robot topics used


def test_every_robot_is_named_in_each_frames_annotations_and_detections(tmp_path):
    bag = record(tmp_path)
    with (bag / "fleet.mcap").open("rb") as f:
        drawn, found = [], []
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            if channel.topic == ann.ANNOTATIONS_TOPIC:
                drawn.append(msg)
            elif channel.topic == ann.DETECTIONS_TOPIC:
                found.append(msg)
    assert len(drawn) == len(found) == 4
    names = [sorted(t.text.split(",")[0] for t in m.texts) for m in drawn]
    assert names == [["robot1", "robot2"]] * 2 + [["robot1"]] + [["robot1", "robot2"]]
    assert [sorted(d.id for d in m.detections) for m in found][2] == ["robot1"]
    # both paths (open strips), then a box and an arrow per robot seen
    assert [p.type for p in drawn[0].points][:2] == [ann.LINE_STRIP, ann.LINE_STRIP]
    assert len(drawn[0].points) == 2 + 2 * 2


def test_a_robot_name_that_is_not_recorded_reads_nothing_and_a_bad_one_is_refused(tmp_path):
    with Recording(record(tmp_path)) as rec:
        assert rec.commands("robot9") == []
    with pytest.raises(CamservoError, match="fleet2"):
        FleetRecorder(tmp_path / "fleet2", {"bad name": Wire()}, clock_s=lambda: 0.0)

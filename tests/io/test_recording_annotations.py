"""A session recording's box, heading, geofence and path as Foxglove ImageAnnotations and
vision_msgs Detection2DArray, decoded from the file alone as Foxglove's Python reader does."""

from __future__ import annotations

import math

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from camservo.io import annotations as ann
from camservo.io.recording import Recorder, Recording
from camservo.types import Box, Frame, RobotPose

FENCE_PX = [(10.0, 40.0), (60.0, 40.0), (50.0, 10.0)]
PATH_PX = [(5.0, 45.0), (30.0, 20.0), (55.0, 30.0)]
BOX = Box(20.0, 15.0, 36.0, 31.0)


def decoded(bag) -> dict[str, list]:
    """Every message by topic, decoded with the definitions the MCAP carries."""
    (mcap,) = bag.glob("*.mcap")
    out: dict[str, list] = {}
    with mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


def record(path, **overlay) -> int:
    image = np.zeros((48, 64, 3), np.uint8)
    pose = RobotPose(28.0, 23.0, math.pi / 2, BOX, 0.1, 0.9, 0.7)
    with Recorder(path, clock_s=lambda: 0.0, **overlay) as rec:
        rec.write_frame(Frame(image, 0.0, 0))
        rec.write_detection(0.0, BOX, 0.8)  # wander: a box, no heading
        rec.write_frame(Frame(image, 0.1, 1))
        rec.write_detection(0.1, BOX, 0.9, pose=pose)  # follow: the pose
        rec.write_frame(Frame(image, 0.2, 2))
        rec.write_detection(0.2, None)  # not seen
        return rec.clock_offset_ns


def test_box_heading_and_geofence_decode_from_the_file_alone(tmp_path):
    offset_ns = record(tmp_path / "w", geofence_px=FENCE_PX)
    msgs = decoded(tmp_path / "w")
    images = [t for t, _ in msgs["/camera/image/compressed"]]
    drawn = msgs[ann.ANNOTATIONS_TOPIC]
    assert [t for t, _ in drawn] == images  # one per frame, at the frame's own stamp
    (_, box_only), (_, with_pose), (_, unseen) = drawn
    fence = box_only.points[0]
    assert fence.type == ann.LINE_LOOP  # closed: the fence's last corner joins its first
    assert [(p.x, p.y) for p in fence.points] == FENCE_PX
    box = box_only.points[1]
    assert box.type == ann.LINE_LOOP and (box.points[0].x, box.points[0].y) == (20.0, 15.0)
    assert len(box_only.points) == 2 and box_only.texts == []  # no heading: no arrow
    kinds = [p.type for p in with_pose.points]
    assert kinds == [ann.LINE_LOOP, ann.LINE_LOOP, ann.LINE_LIST]  # fence, box, arrow
    assert with_pose.texts[0].text == "90 deg, conf 0.70"
    stamp = with_pose.points[1].timestamp
    assert stamp.sec * 1_000_000_000 + stamp.nanosec == offset_ns + 100_000_000
    assert len(unseen.points) == 1  # the fence stays; the robot is gone
    dets = [m for _, m in msgs[ann.DETECTIONS_TOPIC]]
    assert [len(d.detections) for d in dets] == [1, 1, 0]
    first, second = dets[0].detections[0], dets[1].detections[0]
    assert (first.bbox.size_x, first.bbox.center.theta) == (16.0, 0.0)
    assert first.results[0].hypothesis.score == 0.8
    assert second.bbox.center.theta == math.pi / 2
    assert dets[1].header.frame_id == "camera"


def test_the_path_is_an_open_line_strip(tmp_path):
    record(tmp_path / "f", path_px=PATH_PX)
    (_, first), *_ = decoded(tmp_path / "f")[ann.ANNOTATIONS_TOPIC]
    path = first.points[0]
    assert path.type == ann.LINE_STRIP
    assert [(p.x, p.y) for p in path.points] == PATH_PX


def test_the_labelling_steps_still_read_the_custom_detection(tmp_path):
    record(tmp_path / "d")
    with Recording(tmp_path / "d") as rec:
        got = rec.detections()
    assert [(t, b) for t, b, _ in got] == [(0.0, BOX), (0.1, BOX), (0.2, None)]

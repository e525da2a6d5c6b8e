"""The pose as Foxglove ImageAnnotations and vision_msgs Detection2DArray: what they draw,
and that any reader decodes them from the definitions the MCAP carries."""

import math

import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from camservo.io import annotations as ann
from camservo.types import Box, RobotPose


def pose(phi_rad=0.0):
    return RobotPose(50.0, 40.0, phi_rad, Box(30.0, 20.0, 70.0, 60.0), 1.5, 0.8, 0.6)


@pytest.mark.parametrize(
    ("phi_rad", "direction"),
    [(0.0, (1, 0)), (math.pi / 2, (0, -1)), (math.pi, (-1, 0)), (3 * math.pi / 2, (0, 1))],
)
def test_the_arrow_points_along_the_image_heading(phi_rad, direction):
    centre, tip, *barbs = ann.arrow_px(pose(phi_rad))
    assert centre == (50.0, 40.0)
    length = ann.ARROW_OF_BOX * 40.0
    assert tip == pytest.approx((50 + length * direction[0], 40 + length * direction[1]))
    assert len(barbs) == 4 and barbs[0] == tip and barbs[2] == tip  # two barbs at the tip


def test_annotations_round_trip_through_cdr():
    raw = ann.encode_annotations(pose(math.pi / 2), 1_500_000_000)
    msg = ann.decode(raw, ann.ANNOTATIONS_MSGTYPE)
    box, arrow = msg.points
    assert box.type == ann.LINE_LOOP and len(box.points) == 4
    assert arrow.type == ann.LINE_LIST and len(arrow.points) == 6
    assert (box.timestamp.sec, box.timestamp.nanosec) == (1, 500_000_000)
    assert msg.texts[0].text == "90 deg, conf 0.60"
    empty = ann.decode(ann.encode_annotations(None, 0), ann.ANNOTATIONS_MSGTYPE)
    assert (empty.points, empty.texts, empty.circles) == ([], [], [])


def test_detections_carry_centre_size_heading_and_score():
    msg = ann.decode(ann.encode_detections(pose(1.0), 7, "camera"), ann.DETECTIONS_MSGTYPE)
    (d,) = msg.detections
    assert msg.header.frame_id == "camera" and msg.header.stamp.nanosec == 7
    assert (d.bbox.center.position.x, d.bbox.center.position.y) == (50.0, 40.0)
    assert (d.bbox.size_x, d.bbox.size_y, d.bbox.center.theta) == (40.0, 40.0, 1.0)
    assert (d.results[0].hypothesis.class_id, d.results[0].hypothesis.score) == ("robot", 0.8)
    none = ann.decode(ann.encode_detections(None, 7, "camera"), ann.DETECTIONS_MSGTYPE)
    assert none.detections == []


def test_registering_twice_changes_nothing_and_leaves_other_types_alone():
    store = get_typestore(Stores.ROS2_JAZZY)
    ann.register_annotation_types(store)
    before = dict(store.fielddefs)
    ann.register_annotation_types(store)
    assert store.fielddefs == before and "sensor_msgs/msg/Image" in store.types


def annotated_bag(tmp_path):
    """A rosbag2/MCAP bag with one frame's annotations and detections; its .mcap file."""
    bag = tmp_path / "bag"
    writer = Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = ann.add_annotation_connections(writer)
    writer.write(conns[ann.ANNOTATIONS_TOPIC], 5, ann.encode_annotations(pose(), 5))
    writer.write(conns[ann.DETECTIONS_TOPIC], 5, ann.encode_detections(pose(), 5, "camera"))
    writer.close()
    return bag / "bag.mcap"


def test_the_mcap_carries_ros2msg_schemas_a_foxglove_reader_decodes(tmp_path):
    with annotated_bag(tmp_path).open("rb") as f:
        seen = {}
        for schema, channel, message in make_reader(f).iter_messages():
            seen[channel.topic] = (schema.name, schema.encoding, schema.data.decode(), message)
    name, encoding, text, message = seen[ann.ANNOTATIONS_TOPIC]
    assert (name, encoding) == ("foxglove_msgs/msg/ImageAnnotations", "ros2msg")
    assert "MSG: foxglove_msgs/PointsAnnotation" in text
    # A reader with nothing but the schema text (no camservo, no typestore of ours).
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, name))
    store.register(get_types_from_msg(seen[ann.DETECTIONS_TOPIC][2], seen[ann.DETECTIONS_TOPIC][0]))
    msg = store.deserialize_cdr(message.data, name)
    first = msg.points[0].points[0]
    assert (first.x, first.y) == (30.0, 20.0)
    det = store.deserialize_cdr(seen[ann.DETECTIONS_TOPIC][3].data, seen[ann.DETECTIONS_TOPIC][0])
    assert det.detections[0].bbox.size_x == 40.0


def test_mcap_ros2_support_decodes_the_annotations_from_the_file_alone(tmp_path):
    from mcap_ros2.decoder import DecoderFactory

    with annotated_bag(tmp_path).open("rb") as f:
        decoded = {
            channel.topic: msg
            for _, channel, _, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        }
    drawn = decoded[ann.ANNOTATIONS_TOPIC]
    assert (drawn.points[0].points[0].x, drawn.points[0].points[0].y) == (30.0, 20.0)
    assert drawn.texts and drawn.texts[0].text
    assert decoded[ann.DETECTIONS_TOPIC].detections[0].bbox.size_x == 40.0

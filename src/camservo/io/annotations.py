"""A robot's pose as standard messages that Foxglove draws over the image.

Each frame's pose goes out twice, both stamped with the frame's own stamp so that a
viewer pairs them with the image:

- `foxglove_msgs/msg/ImageAnnotations`: the box as a LINE_LOOP of its 4 corners, the
  heading as an arrow (a LINE_LIST: the shaft from the box centre and two barbs), and a
  text with the heading in degrees and the heading confidence. Foxglove's Image panel
  draws it over the image topic it is shown with.
- `vision_msgs/msg/Detection2DArray`: one Detection2D per robot seen (none when it is
  not), the box's centre and size in pixels, `bbox.center.theta` the image heading
  phi_rad (camservo's convention: counter-clockwise on screen from +u, DESIGN.md
  section 2), and the detector's score under class_id "robot".

A frame where the robot is not seen still gets both messages, empty: one pose per frame,
and a viewer clears the last frame's drawing.

Session recordings (camservo.io.recording) add, to every frame's ImageAnnotations, the
wander geofence as a closed LINE_LOOP and the path being followed as an open LINE_STRIP
(both in image pixels, `geofence_px` / `path_px`), and pass a bare Box where no heading is
known (wander): the box alone is drawn, and the Detection2D's theta is 0 with no hypothesis
pose (vision_msgs has no "unknown" heading).

rosbags' typestores lack both packages, so their definitions are registered here from
the .msg files (`register_annotation_types`), and the definitions travel in every MCAP
written with them. The definitions are, field for field:

- foxglove_msgs (Point2, Color, CircleAnnotation, PointsAnnotation, TextAnnotation,
  ImageAnnotations): Foxglove's published ROS 2 schemas,
  https://github.com/foxglove/schemas, ros_foxglove_msgs/ros2/*.msg (MIT licence).
- vision_msgs (Point2D, Pose2D, BoundingBox2D, ObjectHypothesis,
  ObjectHypothesisWithPose, Detection2D, Detection2DArray): ros-perception/vision_msgs
  4.1.1, the release ROS 2 Jazzy ships, https://github.com/ros-perception/vision_msgs,
  branch ros2, vision_msgs/msg/*.msg (Apache-2.0).

Any recording may use them: `add_annotation_connections` adds the two topics to a
rosbags Writer, `encode_annotations` / `encode_detections` make the messages.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from camservo.types import Box, RobotPose

ANNOTATIONS_TOPIC = "/camservo/annotations"
DETECTIONS_TOPIC = "/camservo/detections"
ANNOTATIONS_MSGTYPE = "foxglove_msgs/msg/ImageAnnotations"
DETECTIONS_MSGTYPE = "vision_msgs/msg/Detection2DArray"
ROBOT_CLASS_ID = "robot"

# Dependencies first: get_types_from_msg resolves a field's type against the store.
MSG_DEFINITIONS: dict[str, str] = {
    "foxglove_msgs/msg/Point2": "float64 x\nfloat64 y\n",
    "foxglove_msgs/msg/Color": "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n",
    "foxglove_msgs/msg/CircleAnnotation": """\
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
float64 diameter
float64 thickness
foxglove_msgs/Color fill_color
foxglove_msgs/Color outline_color
""",
    "foxglove_msgs/msg/PointsAnnotation": """\
builtin_interfaces/Time timestamp
uint8 UNKNOWN=0
uint8 POINTS=1
uint8 LINE_LOOP=2
uint8 LINE_STRIP=3
uint8 LINE_LIST=4
uint8 type
foxglove_msgs/Point2[] points
foxglove_msgs/Color outline_color
foxglove_msgs/Color[] outline_colors
foxglove_msgs/Color fill_color
float64 thickness
""",
    "foxglove_msgs/msg/TextAnnotation": """\
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
string text
float64 font_size
foxglove_msgs/Color text_color
foxglove_msgs/Color background_color
""",
    "foxglove_msgs/msg/ImageAnnotations": """\
foxglove_msgs/CircleAnnotation[] circles
foxglove_msgs/PointsAnnotation[] points
foxglove_msgs/TextAnnotation[] texts
""",
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": """\
vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
""",
    "vision_msgs/msg/Detection2D": """\
std_msgs/Header header
vision_msgs/ObjectHypothesisWithPose[] results
vision_msgs/BoundingBox2D bbox
string id
""",
    "vision_msgs/msg/Detection2DArray": """\
std_msgs/Header header
vision_msgs/Detection2D[] detections
""",
}

LINE_LOOP, LINE_STRIP, LINE_LIST = 2, 3, 4
BOX_RGBA = (0.2, 0.9, 0.3, 1.0)
ARROW_RGBA = (1.0, 0.45, 0.1, 1.0)
GEOFENCE_RGBA = (1.0, 0.2, 0.2, 0.9)
PATH_RGBA = (0.2, 0.6, 1.0, 0.9)
TEXT_RGBA = (1.0, 1.0, 1.0, 1.0)
TEXT_BACKGROUND_RGBA = (0.0, 0.0, 0.0, 0.6)
LINE_PX = 2.0
FONT_PX = 14.0
ARROW_OF_BOX = 0.6  # the arrow's length, of the box's larger side
BARB_OF_ARROW = 0.3
BARB_ANGLE_RAD = math.radians(150.0)  # from the arrow's direction
_NS_PER_S = 1_000_000_000


def register_annotation_types(store: Typestore) -> Typestore:
    """store with the foxglove_msgs and vision_msgs types above registered (once)."""
    for msgtype, definition in MSG_DEFINITIONS.items():
        if msgtype not in store.types:
            store.register(get_types_from_msg(definition, msgtype))
    return store


@functools.cache
def annotation_typestore() -> Typestore:
    """ROS 2 Humble's typestore (the one camservo's recordings use; these messages read
    the same in Jazzy) with the annotation types registered."""
    return register_annotation_types(get_typestore(Stores.ROS2_HUMBLE))


def add_annotation_connections(writer: Writer) -> dict[str, Connection]:
    """The annotation and detection topics on an open rosbags Writer; their definitions
    are written into the bag, so any reader decodes them."""
    store = annotation_typestore()
    return {
        ANNOTATIONS_TOPIC: writer.add_connection(
            ANNOTATIONS_TOPIC, ANNOTATIONS_MSGTYPE, typestore=store
        ),
        DETECTIONS_TOPIC: writer.add_connection(
            DETECTIONS_TOPIC, DETECTIONS_MSGTYPE, typestore=store
        ),
    }


def _types() -> dict[str, Any]:
    return annotation_typestore().types


def _time(t_ns: int) -> Any:
    return _types()["builtin_interfaces/msg/Time"](sec=t_ns // _NS_PER_S, nanosec=t_ns % _NS_PER_S)


def _color(rgba: tuple[float, float, float, float]) -> Any:
    return _types()["foxglove_msgs/msg/Color"](*rgba)


def _points(t_ns: int, kind: int, uv_px: list[tuple[float, float]], rgba) -> Any:
    types = _types()
    return types["foxglove_msgs/msg/PointsAnnotation"](
        timestamp=_time(t_ns),
        type=kind,
        points=[types["foxglove_msgs/msg/Point2"](float(u), float(v)) for u, v in uv_px],
        outline_color=_color(rgba),
        outline_colors=[],
        fill_color=_color((0.0, 0.0, 0.0, 0.0)),
        thickness=LINE_PX,
    )


def arrow_px(pose: RobotPose) -> list[tuple[float, float]]:
    """The heading arrow as a LINE_LIST: the shaft from the box centre along phi, then two
    barbs at its tip. On screen v points down, so phi's direction is (cos, -sin)."""
    (cu, cv), box = pose.box.centre_px, pose.box
    length_px = ARROW_OF_BOX * max(box.width_px, box.height_px)
    tip = (cu + length_px * math.cos(pose.phi_rad), cv - length_px * math.sin(pose.phi_rad))
    lines = [(cu, cv), tip]
    for side in (1.0, -1.0):
        a = pose.phi_rad + side * BARB_ANGLE_RAD
        barb = BARB_OF_ARROW * length_px
        lines += [tip, (tip[0] + barb * math.cos(a), tip[1] - barb * math.sin(a))]
    return lines


def heading_text(pose: RobotPose) -> str:
    return f"{math.degrees(pose.phi_rad):.0f} deg, conf {pose.heading_confidence:.2f}"


Points = list[tuple[float, float]]


def _robot_marks(pose: RobotPose | Box, t_ns: int, label: str | None) -> tuple[list, list]:
    """One robot's box, and with a heading its arrow; its text: the label (a robot's
    name, of several) and the heading."""
    types = _types()
    box = pose.box if isinstance(pose, RobotPose) else pose
    u1, v1, u2, v2 = box.xyxy_px
    points = [_points(t_ns, LINE_LOOP, [(u1, v1), (u2, v1), (u2, v2), (u1, v2)], BOX_RGBA)]
    words = [label] if label else []
    if isinstance(pose, RobotPose):
        points.append(_points(t_ns, LINE_LIST, arrow_px(pose), ARROW_RGBA))
        words.append(heading_text(pose))
    if not words:
        return points, []
    text = types["foxglove_msgs/msg/TextAnnotation"](
        timestamp=_time(t_ns),
        position=types["foxglove_msgs/msg/Point2"](float(u1), float(max(v1 - 4.0, FONT_PX))),
        text=", ".join(words),
        font_size=FONT_PX,
        text_color=_color(TEXT_RGBA),
        background_color=_color(TEXT_BACKGROUND_RGBA),
    )
    return points, [text]


def _annotations(
    robots: list[tuple[RobotPose | Box, str | None]],
    t_ns: int,
    geofence_px: Points | None,
    paths_px: list[Points],
) -> Any:
    points, texts = [], []
    if geofence_px:
        points.append(_points(t_ns, LINE_LOOP, list(geofence_px), GEOFENCE_RGBA))
    for path in paths_px:
        points.append(_points(t_ns, LINE_STRIP, list(path), PATH_RGBA))
    for pose, label in robots:
        marks, words = _robot_marks(pose, t_ns, label)
        points += marks
        texts += words
    return _types()[ANNOTATIONS_MSGTYPE](circles=[], points=points, texts=texts)


def image_annotations(
    pose: RobotPose | Box | None,
    t_ns: int,
    *,
    geofence_px: Points | None = None,
    path_px: Points | None = None,
) -> Any:
    """The ImageAnnotations message of one frame: the box, with the heading arrow and its
    text when pose is a RobotPose (nothing of the robot when None), and the geofence and
    path when given."""
    robots = [(pose, None)] if pose is not None else []
    return _annotations(robots, t_ns, geofence_px, [path_px] if path_px else [])


def fleet_annotations(
    poses: dict[str, RobotPose | None], t_ns: int, paths_px: dict[str, Points] | None = None
) -> Any:
    """The ImageAnnotations of one frame of several robots: each robot seen with its
    name (and heading), and each robot's path."""
    robots = [(pose, name) for name, pose in poses.items() if pose is not None]
    return _annotations(robots, t_ns, None, list((paths_px or {}).values()))


def _detection(pose: RobotPose | Box, header: Any, score: float, name: str) -> Any:
    """One Detection2D: a bare Box has theta 0 and score `score` (a RobotPose carries its
    own)."""
    types = _types()
    box = pose.box if isinstance(pose, RobotPose) else pose
    phi_rad = pose.phi_rad if isinstance(pose, RobotPose) else 0.0
    score = pose.detection_score if isinstance(pose, RobotPose) else score
    (cu, cv) = box.centre_px
    geometry = "geometry_msgs/msg/"
    identity = types[geometry + "Pose"](
        position=types[geometry + "Point"](0.0, 0.0, 0.0),
        orientation=types[geometry + "Quaternion"](0.0, 0.0, 0.0, 1.0),
    )
    hypothesis = types["vision_msgs/msg/ObjectHypothesisWithPose"](
        hypothesis=types["vision_msgs/msg/ObjectHypothesis"](
            class_id=ROBOT_CLASS_ID, score=float(score)
        ),
        pose=types[geometry + "PoseWithCovariance"](
            pose=identity, covariance=np.zeros(36, np.float64)
        ),
    )
    bbox = types["vision_msgs/msg/BoundingBox2D"](
        center=types["vision_msgs/msg/Pose2D"](
            position=types["vision_msgs/msg/Point2D"](float(cu), float(cv)),
            theta=float(phi_rad),
        ),
        size_x=float(box.width_px),
        size_y=float(box.height_px),
    )
    return types["vision_msgs/msg/Detection2D"](
        header=header, results=[hypothesis], bbox=bbox, id=name
    )


def _header(t_ns: int, frame_id: str) -> Any:
    return _types()["std_msgs/msg/Header"](stamp=_time(t_ns), frame_id=frame_id)


def detection_array(
    pose: RobotPose | Box | None, t_ns: int, frame_id: str, score: float = 1.0
) -> Any:
    """The Detection2DArray message of one frame (no detections when not seen); a bare Box
    has theta 0 and score `score` (a RobotPose carries its own)."""
    header = _header(t_ns, frame_id)
    found = [_detection(pose, header, score, ROBOT_CLASS_ID)] if pose is not None else []
    return _types()[DETECTIONS_MSGTYPE](header=header, detections=found)


def fleet_detections(poses: dict[str, RobotPose | None], t_ns: int, frame_id: str) -> Any:
    """The Detection2DArray of one frame of several robots: one Detection2D per robot
    seen, its id the robot's name."""
    header = _header(t_ns, frame_id)
    found = [_detection(p, header, 1.0, n) for n, p in poses.items() if p is not None]
    return _types()[DETECTIONS_MSGTYPE](header=header, detections=found)


def serialized(msg: Any, msgtype: str) -> bytes:
    """A message of one of the annotation types as CDR bytes."""
    return bytes(annotation_typestore().serialize_cdr(msg, msgtype))


def encode_annotations(
    pose: RobotPose | Box | None,
    t_ns: int,
    *,
    geofence_px: Points | None = None,
    path_px: Points | None = None,
) -> bytes:
    """A serialized (CDR) ImageAnnotations for one frame (see image_annotations)."""
    msg = image_annotations(pose, t_ns, geofence_px=geofence_px, path_px=path_px)
    return bytes(annotation_typestore().serialize_cdr(msg, ANNOTATIONS_MSGTYPE))


def encode_detections(
    pose: RobotPose | Box | None, t_ns: int, frame_id: str, score: float = 1.0
) -> bytes:
    """A serialized (CDR) Detection2DArray for one frame (see detection_array)."""
    msg = detection_array(pose, t_ns, frame_id, score)
    return bytes(annotation_typestore().serialize_cdr(msg, DETECTIONS_MSGTYPE))


def decode(raw: bytes, msgtype: str) -> Any:
    """A message of one of the annotation types (or any Humble type) from its CDR bytes."""
    return annotation_typestore().deserialize_cdr(raw, msgtype)

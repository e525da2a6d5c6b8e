"""Footage sources give every frame in order; bad footage is one line; cameras take
/dev/videoN and GStreamer strings; a video that ends mid-step stops it in one line."""

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from camservo.errors import CamservoError
from camservo.io import camera as camera_module
from camservo.io.camera import CameraConfig, OpenCvCamera, SourceEndedError
from camservo.io.footage import (
    BagFootage,
    ImageFootage,
    VideoFootage,
    footage_kind,
    is_footage,
    open_footage,
)

W, H, FPS = 64, 48, 20.0
JAZZY = get_typestore(Stores.ROS2_JAZZY)


def level(i):
    """Frame i's grey level: its order is read back from the picture itself."""
    return 20 + 15 * i


def picture(i, w=W, h=H):
    return np.full((h, w, 3), level(i), np.uint8)


def write_mp4(path, n, fps=FPS):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (W, H))
    for i in range(n):
        out.write(picture(i))
    out.release()
    return path


def levels(frames):
    return [round((float(f.image_bgr.mean()) - 20) / 15) for f in frames]


def image_msg(i, encoding, t_ns):
    bgr = picture(i)
    bgr[0, 0] = (255, 0, 0)  # blue in BGR: tells the colour order apart
    data = {
        "bgr8": bgr,
        "rgb8": bgr[:, :, ::-1],
        "mono8": bgr[:, :, :1],
    }[encoding]
    t = JAZZY.types
    stamp = t["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="cam")
    ch = data.shape[2]
    return t["sensor_msgs/msg/Image"](
        header=header,
        height=H,
        width=W,
        encoding=encoding,
        is_bigendian=0,
        step=W * ch,
        data=np.ascontiguousarray(data).reshape(-1),
    )


def compressed_msg(i, fmt, t_ns):
    t = JAZZY.types
    stamp = t["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    ok, buf = cv2.imencode(f".{fmt.replace('jpeg', 'jpg')}", picture(i))
    assert ok
    return t["sensor_msgs/msg/CompressedImage"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="cam"),
        format=fmt,
        data=buf.reshape(-1),
    )


T0_NS = 1_700_000_000_000_000_000  # a ROS time, as someone else's robot records


def write_bag(path, topics, n=5, storage=StoragePlugin.MCAP):
    """A rosbag2 bag as another tool writes one: topic -> 'rgb8', 'jpeg', ... or a
    non-image type."""
    writer = Writer(path, version=8, storage_plugin=storage)
    writer.open()
    for topic, kind in topics.items():
        if kind == "string":
            conn = writer.add_connection(topic, "std_msgs/msg/String", typestore=JAZZY)
            for i in range(n):
                msg = JAZZY.types["std_msgs/msg/String"](data=f"hello {i}")
                writer.write(conn, T0_NS + i, JAZZY.serialize_cdr(msg, "std_msgs/msg/String"))
            continue
        compressed = kind in ("jpeg", "png")
        msgtype = "sensor_msgs/msg/" + ("CompressedImage" if compressed else "Image")
        conn = writer.add_connection(topic, msgtype, typestore=JAZZY)
        for i in range(n):
            t_ns = T0_NS + i * 50_000_000
            msg = compressed_msg(i, kind, t_ns) if compressed else image_msg(i, kind, t_ns)
            writer.write(conn, t_ns + 1000, JAZZY.serialize_cdr(msg, msgtype))
    writer.close()
    return path


def test_a_video_file_gives_every_frame_in_order_stamped_from_its_index(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", 12)
    with open_footage(str(video), start_s=5.0) as footage:
        frames = list(footage)
    assert isinstance(footage, VideoFootage) and footage.dropped == 0
    assert [f.index for f in frames] == list(range(12))
    assert levels(frames) == list(range(12))
    assert [f.t_s for f in frames] == pytest.approx([5.0 + i / FPS for i in range(12)])


def test_an_image_folder_and_a_glob_give_sorted_images(tmp_path):
    for i in (3, 0, 2, 1):
        cv2.imwrite(str(tmp_path / f"img_{i:03d}.png"), picture(i))
    cv2.imwrite(str(tmp_path / "img_004.jpg"), picture(4))
    (tmp_path / "notes.txt").write_text("not an image")
    with open_footage(str(tmp_path), image_fps=10.0) as footage:
        frames = list(footage)
    assert isinstance(footage, ImageFootage)
    assert levels(frames) == [0, 1, 2, 3, 4]
    assert [f.t_s for f in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    with open_footage(str(tmp_path / "img_*.png")) as footage:
        assert levels(footage) == [0, 1, 2, 3]


@pytest.mark.parametrize("kind", ["rgb8", "bgr8", "mono8", "jpeg", "png"])
def test_a_bag_s_image_topic_gives_every_message_in_order(tmp_path, kind):
    bag = write_bag(tmp_path / "bag", {"/image_raw": kind, "/chatter": "string"})
    with open_footage(str(bag)) as footage:
        frames = list(footage)
    assert isinstance(footage, BagFootage) and footage.topic == "/image_raw"
    assert levels(frames) == [0, 1, 2, 3, 4] or kind == "jpeg"
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    # The header stamps: the bag's own timeline (ROS time), not the log times.
    assert [f.t_s for f in frames] == pytest.approx([(T0_NS + i * 5e7) / 1e9 for i in range(5)])
    if kind in ("rgb8", "bgr8"):
        assert tuple(frames[0].image_bgr[0, 0]) == (255, 0, 0)  # colour order kept


def test_a_sqlite3_bag_and_a_bare_mcap_file_are_read_too(tmp_path):
    db3 = write_bag(tmp_path / "db3bag", {"/cam": "bgr8"}, storage=StoragePlugin.SQLITE3)
    with open_footage(str(db3)) as footage:
        assert levels(footage) == [0, 1, 2, 3, 4]
    mcap = write_bag(tmp_path / "m", {"/cam": "png"})
    with open_footage(str(mcap / "m.mcap")) as footage:
        assert levels(footage) == [0, 1, 2, 3, 4]


def test_a_bag_with_several_image_topics_needs_one_chosen(tmp_path):
    bag = write_bag(tmp_path / "bag", {"/left": "rgb8", "/right": "jpeg", "/chatter": "string"})
    with pytest.raises(CamservoError, match=r"2 image topics \(/left, /right\); choose one"):
        open_footage(str(bag))
    with open_footage(str(bag), topic="/right") as footage:
        assert footage.msgtype == "sensor_msgs/msg/CompressedImage"
        assert len(list(footage)) == 5


@pytest.mark.parametrize(
    ("topic", "match"),
    [
        ("/chatter", r"topic '/chatter' is std_msgs/msg/String, not sensor_msgs"),
        ("/nope", r"no topic '/nope' \(its image topics: /cam\)"),
    ],
)
def test_a_topic_that_is_not_an_image_is_one_line(tmp_path, topic, match):
    bag = write_bag(tmp_path / "bag", {"/cam": "rgb8", "/chatter": "string"})
    with pytest.raises(CamservoError, match=match) as err:
        open_footage(str(bag), topic=topic)
    assert "\n" not in str(err.value)


def make_bad(tmp_path, what):
    if what == "missing":
        return str(tmp_path / "nothing.mp4")
    if what == "empty folder":
        (tmp_path / "empty").mkdir()
        return str(tmp_path / "empty")
    if what == "corrupt video":
        (tmp_path / "broken.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"junk" * 50)
        return str(tmp_path / "broken.mp4")
    if what == "not a bag":
        (tmp_path / "notes.mcap").write_text("this is no bag")
        return str(tmp_path / "notes.mcap")
    if what == "no image topic":
        return str(write_bag(tmp_path / "bag", {"/chatter": "string"}))
    if what == "glob":
        return str(tmp_path / "*.png")
    raise AssertionError(what)


@pytest.mark.parametrize(
    ("what", "match"),
    [
        ("missing", r"footage '.*nothing.mp4': no such file or folder"),
        ("empty folder", r"folder '.*empty': no jpg or png images"),
        ("corrupt video", r"video file '.*broken.mp4': not a video OpenCV can read"),
        ("not a bag", r"bag '.*notes.mcap': not a readable rosbag2/MCAP bag"),
        ("no image topic", r"bag '.*bag': no image topic \(it has /chatter"),
        ("glob", r"images '.*\*.png': no jpg or png file matches"),
    ],
)
def test_bad_footage_is_one_line_naming_it(tmp_path, what, match):
    with pytest.raises(CamservoError, match=match) as err:
        open_footage(make_bad(tmp_path, what))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("source", "kind"),
    [
        ("0", "live"),
        ("/dev/video2", "live"),
        ("rtsp://cam/stream", "live"),
        ("v4l2src device=/dev/video0 ! videoconvert ! appsink", "live"),
        ("clip.mp4", "video"),
        ("frames/*.jpg", "images"),
        ("run.mcap", "bag"),
    ],
)
def test_the_kind_of_footage_is_told_from_its_text(source, kind):
    assert footage_kind(source) == kind


def test_only_footage_that_exists_is_footage(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", 2)
    assert is_footage(str(video)) and is_footage(str(tmp_path))
    assert not is_footage("0") and not is_footage("/dev/video0")
    assert not is_footage(str(tmp_path / "none.mp4"))


def test_a_missing_video_device_is_one_line():
    with pytest.raises(CamservoError, match=r"camera '/dev/video97': no such video device"):
        OpenCvCamera(CameraConfig(source="/dev/video97"))


def test_a_gstreamer_pipeline_and_a_video_device_open_with_their_backends(monkeypatch):
    pipeline = "videotestsrc num-buffers=3 ! videoconvert ! appsink"
    if not camera_module.has_gstreamer():
        with pytest.raises(CamservoError, match="built without GStreamer") as err:
            OpenCvCamera(CameraConfig(source=pipeline))
        assert "\n" not in str(err.value)
    opened = []

    class Capture:
        def __init__(self, source, backend=None):
            opened.append((source, backend))

        def isOpened(self):  # noqa: N802 - OpenCV's name
            return False

        def release(self):
            pass

    monkeypatch.setattr(camera_module.cv2, "VideoCapture", Capture)
    monkeypatch.setattr(camera_module, "has_gstreamer", lambda: True)
    with pytest.raises(CamservoError, match="cannot be opened"):
        OpenCvCamera(CameraConfig(source=pipeline))
    assert opened == [(pipeline, cv2.CAP_GSTREAMER)]
    opened.clear()
    camera_module.open_capture("/dev/video5")
    camera_module.open_capture("3")
    assert opened == [("/dev/video5", cv2.CAP_V4L2), (3, None)]


def test_a_camera_file_that_ends_is_a_stop_iteration_and_a_one_line_error(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", 4)
    cfg = CameraConfig(source=str(video), realtime_file=False)
    with OpenCvCamera(cfg) as cam:
        assert len(list(cam)) >= 1  # iterating just stops
    with OpenCvCamera(cfg) as cam, pytest.raises(SourceEndedError) as err:
        while True:
            cam.read()
    assert isinstance(err.value, StopIteration) and isinstance(err.value, CamservoError)
    assert "clip.mp4' ended after 4 frames" in str(err.value)

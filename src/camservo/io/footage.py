"""Footage: frames read one after another, every one of them, for `camservo track`.

`open_footage(source)` tells the kind of source from its text and opens it:

- a video file: every frame in order, stamped `start_s + index / fps` (its own timeline);
- a folder of images (jpg, jpeg, png, bmp), a glob of them, or one image: sorted by
  name, stamped `start_s + index / image_fps`;
- a rosbag2 directory, an .mcap or .db3 file (or a ROS 1 .bag), read with rosbags'
  AnyReader (the bag's own message definitions, else ROS 2 Jazzy's): one topic of
  `sensor_msgs/msg/Image` or `sensor_msgs/msg/CompressedImage`, every message in order,
  stamped with its header stamp (the log time where the header has none): the bag's own
  timeline, already ROS time;
- a live camera (a USB index, /dev/videoN, a GStreamer pipeline, an RTSP/HTTP URL): the
  newest frame as it comes (`camservo.io.camera.OpenCvCamera`), so a slow reader drops
  frames and counts them; stamped with the wall clock (ROS time) at arrival.

A file or a bag never drops a frame: `read` decodes the next one when asked. Each ends
with `SourceEndedError` (a StopIteration). Bad input is a one-line CamservoError naming it.
"""

from __future__ import annotations

import glob
import math
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from camservo.errors import CamservoError
from camservo.io.base import FrameSource
from camservo.io.camera import CameraConfig, OpenCvCamera, SourceEndedError, is_live_source
from camservo.types import Frame

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")
BAG_SUFFIXES = (".mcap", ".db3", ".bag")
IMAGE_MSGTYPE = "sensor_msgs/msg/Image"
COMPRESSED_MSGTYPE = "sensor_msgs/msg/CompressedImage"
IMAGE_MSGTYPES = (IMAGE_MSGTYPE, COMPRESSED_MSGTYPE)
# Raw encodings read, and the OpenCV conversion of each to BGR (None: already BGR).
RAW_ENCODINGS: dict[str, tuple[int, int | None]] = {
    "bgr8": (3, None),
    "rgb8": (3, cv2.COLOR_RGB2BGR),
    "mono8": (1, cv2.COLOR_GRAY2BGR),
    "8uc1": (1, cv2.COLOR_GRAY2BGR),
    "8uc3": (3, None),
    "bgra8": (4, cv2.COLOR_BGRA2BGR),
    "rgba8": (4, cv2.COLOR_RGBA2BGR),
}
_NS_PER_S = 1_000_000_000


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


class Footage(FrameSource):
    """A source read to its end; `live` ones hand out their newest frame instead."""

    live = False
    name = ""
    total_frames: int | None = None  # None when the source cannot tell beforehand

    @property
    def dropped(self) -> int:
        """Frames that came and were never read: 0 for a file or a bag."""
        return 0

    @property
    def skipped(self) -> int:
        """Frames that could not be decoded and were passed over (a damaged message)."""
        return 0

    def describe(self) -> str:
        count = f"{self.total_frames} frames" if self.total_frames is not None else "live"
        return f"{self.name} ({count})"


class VideoFootage(Footage):
    def __init__(self, path: Path, start_s: float = 0.0) -> None:
        self.path, self.start_s, self.name = Path(path), float(start_s), f"video file {path}"
        self.cap = cv2.VideoCapture(str(self.path))
        if not self.cap.isOpened():
            self.cap.release()
            raise CamservoError(f"video file {str(path)!r}: not a video OpenCV can read")
        self.fps = float(self.cap.get(cv2.CAP_PROP_FPS))
        count = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.total_frames = count if count > 0 else None
        if not (math.isfinite(self.fps) and self.fps > 0):
            self.cap.release()
            raise CamservoError(f"video file {str(path)!r}: it has no frame rate")
        self._index = 0
        self._first = self._decode()
        if self._first is None:
            self.cap.release()
            raise CamservoError(f"video file {str(path)!r}: no frame of it decodes (corrupt?)")

    def _decode(self) -> np.ndarray | None:
        ok, image = self.cap.read()
        return image if ok and image is not None and image.ndim == 3 else None

    def read(self) -> Frame:
        image, self._first = (self._first, None) if self._first is not None else (None, None)
        image = image if image is not None else self._decode()
        if image is None:
            raise SourceEndedError(f"{self.name} ended after {self._index} frames")
        frame = Frame(image, self.start_s + self._index / self.fps, self._index)
        self._index += 1
        return frame

    def close(self) -> None:
        self.cap.release()


class ImageFootage(Footage):
    """Images in the order of their sorted names."""

    def __init__(self, paths: list[Path], name: str, fps: float, start_s: float = 0.0) -> None:
        self.paths, self.name, self.fps, self.start_s = paths, name, float(fps), float(start_s)
        self.total_frames = len(paths)
        self._index = 0

    def read(self) -> Frame:
        if self._index >= len(self.paths):
            raise SourceEndedError(f"{self.name} ended after {self._index} images")
        path = self.paths[self._index]
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise CamservoError(f"image {str(path)!r}: not an image OpenCV can read")
        frame = Frame(image, self.start_s + self._index / self.fps, self._index)
        self._index += 1
        return frame


class BagFootage(Footage):
    """One image topic of a rosbag2 (or ROS 1) bag, every message in log-time order."""

    def __init__(self, path: Path, topic: str | None = None) -> None:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        try:
            self.reader = AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
            self.reader.open()
        except Exception as exc:  # rosbags raises many kinds for a file that is no bag
            raise CamservoError(
                f"bag {str(path)!r}: not a readable rosbag2/MCAP bag ({_one_line(exc)})"
            ) from None
        try:
            self.connection = self._choose(topic)
        except BaseException:
            self.reader.close()
            raise
        self.topic, self.msgtype = self.connection.topic, self.connection.msgtype
        self.name = f"bag {path} topic {self.topic}"
        self.total_frames = int(self.connection.msgcount)
        self._messages = self.reader.messages(connections=[self.connection])
        self._index = self._skipped = 0
        self.unreadable: list[str] = []

    def _choose(self, topic: str | None) -> Any:
        conns = {c.topic: c for c in self.reader.connections}
        images = sorted(t for t, c in conns.items() if c.msgtype in IMAGE_MSGTYPES)
        listed = ", ".join(images) or "none"
        if topic is None:
            if len(images) == 1:
                return conns[images[0]]
            if not images:
                found = ", ".join(f"{t} ({c.msgtype})" for t, c in sorted(conns.items()))
                raise CamservoError(f"bag {str(self.path)!r}: no image topic (it has {found})")
            raise CamservoError(
                f"bag {str(self.path)!r}: {len(images)} image topics ({listed}); choose one "
                "with --topic"
            )
        if topic not in conns:
            raise CamservoError(
                f"bag {str(self.path)!r}: no topic {topic!r} (its image topics: {listed})"
            )
        if conns[topic].msgtype not in IMAGE_MSGTYPES:
            raise CamservoError(
                f"bag {str(self.path)!r}: topic {topic!r} is {conns[topic].msgtype}, not "
                f"{' or '.join(IMAGE_MSGTYPES)} (its image topics: {listed})"
            )
        return conns[topic]

    @property
    def skipped(self) -> int:
        return self._skipped

    def read(self) -> Frame:
        while True:
            try:
                _, log_ns, raw = next(self._messages)
            except StopIteration:
                raise SourceEndedError(f"{self.name} ended after {self._index} messages") from None
            except Exception as exc:
                raise CamservoError(f"{self.name}: damaged bag ({_one_line(exc)})") from None
            position = self._index + self._skipped
            try:
                msg = self.reader.deserialize(raw, self.msgtype)
                image = image_bgr(msg, self.msgtype)
            except CamservoError:
                raise
            except Exception as exc:  # one damaged message: skip it, count it
                self._skipped += 1
                self.unreadable.append(f"message {position}: {_one_line(exc)}")
                continue
            stamp_ns = int(msg.header.stamp.sec) * _NS_PER_S + int(msg.header.stamp.nanosec)
            t_s = (stamp_ns or log_ns) / _NS_PER_S
            frame = Frame(image, t_s, self._index)
            self._index += 1
            return frame

    def close(self) -> None:
        if self.reader.stack is not None:
            self.reader.close()


def image_bgr(msg: Any, msgtype: str) -> np.ndarray:
    """A BGR uint8 picture from a sensor_msgs Image or CompressedImage message."""
    if msgtype == COMPRESSED_MSGTYPE:
        fmt = str(msg.format).lower()
        if "compresseddepth" in fmt:
            raise CamservoError(f"compressed images of format {msg.format!r} are depth, not colour")
        image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise ValueError(f"its {msg.format or 'compressed'} data does not decode")
        return image
    encoding = str(msg.encoding).lower()
    if encoding not in RAW_ENCODINGS:
        raise CamservoError(
            f"images of encoding {msg.encoding!r} are not read (only {', '.join(RAW_ENCODINGS)})"
        )
    channels, conversion = RAW_ENCODINGS[encoding]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, np.uint8)
    if step < w * channels or data.size < h * step:
        raise ValueError(f"{data.size} bytes for a {w}x{h} {encoding} image of step {step}")
    rows = data[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if conversion is None:
        return np.ascontiguousarray(rows)
    return cv2.cvtColor(rows, conversion)


class LiveFootage(Footage):
    """A live camera: the newest frame as it comes, stamped with the wall clock."""

    live = True

    def __init__(self, source: str) -> None:
        self.camera = OpenCvCamera(CameraConfig(source=source))
        self.name = f"camera {source}"

    @property
    def dropped(self) -> int:
        return self.camera.dropped

    def read(self) -> Frame:
        frame = self.camera.read()
        # The camera stamps on the monotonic clock; ROS time is the wall clock.
        wall_s = time.time() - (time.monotonic() - frame.t_s)
        return Frame(frame.image_bgr, wall_s, frame.index)

    def now_s(self) -> float:
        return time.time()

    def close(self) -> None:
        self.camera.close()


def _is_glob(source: str) -> bool:
    return any(ch in source for ch in "*?[")


def _images_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


def _is_bag_dir(folder: Path) -> bool:
    return (folder / "metadata.yaml").is_file() or any(
        p.suffix in (".mcap", ".db3") for p in folder.iterdir()
    )


def footage_kind(source: str) -> str:
    """'live', 'images', 'bag' or 'video': what open_footage makes of source."""
    if is_live_source(source):
        return "live"
    if _is_glob(source):
        return "images"
    path = Path(source)
    if path.is_dir():
        return "bag" if _is_bag_dir(path) else "images"
    if path.suffix.lower() in BAG_SUFFIXES:
        return "bag"
    return "images" if path.suffix.lower() in IMAGE_SUFFIXES else "video"


def is_footage(source: str) -> bool:
    """A recorded file, folder or bag that exists (not a camera): footage to track."""
    kind = footage_kind(source)
    if kind == "live":
        return False
    if kind == "images" and _is_glob(source):
        return bool(glob.glob(source))
    return Path(source).exists()


def open_footage(
    source: str, topic: str | None = None, start_s: float = 0.0, image_fps: float = 30.0
) -> Footage:
    """The footage source's frames, read one after another (see the module's notes)."""
    kind = footage_kind(source)
    if topic is not None and kind != "bag":
        raise CamservoError(f"footage {source!r}: a topic ({topic!r}) is for a bag; this is {kind}")
    if kind == "live":
        return LiveFootage(source)
    if kind == "images" and _is_glob(source):
        paths = sorted(Path(p) for p in glob.glob(source) if p.lower().endswith(IMAGE_SUFFIXES))
        if not paths:
            raise CamservoError(f"images {source!r}: no jpg or png file matches")
        return ImageFootage(paths, f"images {source}", image_fps, start_s)
    path = Path(source)
    if not path.exists():
        raise CamservoError(f"footage {source!r}: no such file or folder")
    if kind == "bag":
        return BagFootage(path, topic)
    if kind == "images":
        paths = _images_in(path) if path.is_dir() else [path]
        if not paths:
            raise CamservoError(f"folder {source!r}: no jpg or png images in it (and not a bag)")
        return ImageFootage(paths, f"images in {source}", image_fps, start_s)
    if not path.is_file():
        raise CamservoError(f"video file {source!r}: not a file")
    return VideoFootage(path, start_s)

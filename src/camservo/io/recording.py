"""Session recordings: camera frames, velocity commands and simulator truth in one bag.

A recording is a rosbag2 bag in MCAP storage (see recording_format for topics and types),
so Foxglove and `ros2 bag` open it directly. `Recorder` writes one and survives SIGKILL:
it flushes a complete MCAP chunk to disk every flush_interval_s of stamped time, and
`Recording` salvages a killed recording (`recover_recording`) before reading it.
`Recording` reads frames by index or time without decoding the whole bag, and finds the
frames whose bytes were damaged (recording_format: each frame carries a checksum).

Times: the bag's stamps are wall-clock ROS time (recording_format's docstring). The
Recorder takes times on its camera's clock (`clock_s`, the camera's now_s) and maps them
with one offset taken when it opens; `Recording` subtracts the offset again, so every time
it gives (Frame.t_s, times_s, frame_at, commands, truths, detections, published_commands)
is on the camera's clock, as the loops saw it, for old and new recordings alike;
`clock_offset_ns` turns them back into ROS time.

Every command the robot link publishes (its repeats and watchdog zeros included) goes in
too when the Recorder listens to the link (`Recorder.listen`), and each frame's detection
goes out both as camservo's own RobotDetection and as Foxglove's ImageAnnotations (box,
heading, geofence, path) with a vision_msgs Detection2DArray.
"""

from __future__ import annotations

import contextlib
import math
import operator
import threading
import time
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

from camservo.errors import CamservoError
from camservo.io import annotations as ann
from camservo.io.base import RECORDING_JPEG_QUALITY, ClosedOnExit, RobotLink
from camservo.io.recording_format import (
    CMD_VEL_TOPIC,
    DETECTION_TOPIC,
    FRAME_INDEX_FILENAME,
    IMAGE_FRAME_ID,
    IMAGE_TOPIC,
    METADATA_FILENAME,
    PUBLISH_REASONS,
    PUBLISHED_REASON_TOPIC,
    PUBLISHED_TOPIC,
    TRUTH_TOPIC,
    UnreadableFrameError,
    add_standard_connections,
    camservo_typestore,
    clock_metadata_record,
    clock_offset_from,
    custom_data,
    decode_command,
    decode_detection,
    decode_frame,
    decode_reason,
    decode_truth,
    encode_command,
    encode_command_ns,
    encode_detection,
    encode_frame,
    encode_reason,
    encode_truth,
    mcap_storage,
    new_bag_writer,
    one_line_errors,
    read_frame_index,
    robot_topic,
    t_s_to_ns,
    topic_msgtype,
    write_frame_index,
)
from camservo.io.recording_recover import recover_recording, try_lock_exclusive
from camservo.truth import GroundTruth
from camservo.types import Box, Frame, RobotPose, Twist

__all__ = [
    "CMD_VEL_TOPIC",
    "DETECTION_TOPIC",
    "FRAME_INDEX_FILENAME",
    "IMAGE_TOPIC",
    "PUBLISHED_TOPIC",
    "TRUTH_TOPIC",
    "FrameIndexError",
    "PublishedCommand",
    "Recorder",
    "Recording",
    "UnreadableFrameError",
    "camservo_typestore",
    "recover_recording",
]


# A flipped bit spoils a frame or two and leaves the rest sound: up to 3 unreadable frames,
# or 5 % of a recording's frames, are skipped. More is a damaged copy or a failing disk,
# whose frames that still decode may be wrong where no check sees it (a recording older
# than the frame checksum has none): such a recording is refused, to be recorded again.
MAX_UNREADABLE_SHARE = 0.05
UNREADABLE_SKIPPED_ANYWAY = 3


class FrameIndexError(CamservoError, IndexError):
    """A frame index or time outside the recording."""


@dataclass(frozen=True)
class PublishedCommand:
    """One command the robot link put on the wire: t_s on the recording's camera clock,
    why one of recording_format.PUBLISH_REASONS."""

    t_s: float
    twist: Twist
    why: str


Points = list[tuple[float, float]]


class Recorder(ClosedOnExit):
    """Writes a session recording to a new bag directory at path.

    Times passed in are on clock_s (the camera's now_s: monotonic on real runs, sim time in
    the simulator); the bag gets them as wall-clock ROS time, offset by wall now minus
    clock_s() when the recorder opens. geofence_px and path_px (image pixels), when given,
    are drawn in every frame's ImageAnnotations. Thread-safe: a link's repeat thread
    reports its commands while the loop records frames.

    Kill-safe: whenever the stamped time has advanced by flush_interval_s since the last
    flush (and on the first message), the pending chunk is closed and written to the
    file, so a SIGKILL loses at most about flush_interval_s of data.
    """

    def __init__(
        self,
        path: Path,
        *,
        clock_s: Callable[[], float] = time.monotonic,
        geofence_px: Points | None = None,
        path_px: Points | None = None,
        jpeg_quality: int = RECORDING_JPEG_QUALITY,
        flush_interval_s: float = 1.0,
        robots: tuple[str, ...] = (),
    ) -> None:
        self.path = Path(path)
        self.robots = tuple(robots)  # several: their topics under their names
        if not 0 <= jpeg_quality <= 100:
            raise CamservoError(f"{self.path}: jpeg_quality must be in 0..100, got {jpeg_quality}")
        if not (math.isfinite(flush_interval_s) and flush_interval_s >= 0.0):
            raise CamservoError(
                f"{self.path}: flush_interval_s must be finite and >= 0, got {flush_interval_s!r}"
            )
        if self.path.exists() or self.path.is_symlink():
            raise CamservoError(f"{self.path}: already exists, refusing to overwrite it")
        self._jpeg_quality = int(jpeg_quality)
        self._flush_interval_ns = round(float(flush_interval_s) * 1e9)
        self.clock_offset_ns = time.time_ns() - round(float(clock_s()) * 1e9)
        """Wall-clock ROS time minus clock_s, in ns: what the bag's stamps add."""
        self._overlay = {"geofence_px": geofence_px, "path_px": path_px}
        self._lock = threading.RLock()
        self._writer, self._storage, self._connections = self._open()
        self._frame_stamps_ns: list[int] = []
        self._last_flush_ns: int | None = None
        self._unflushed = 0
        self._closed = False
        self._links: list[RobotLink] = []

    def _open(self) -> tuple[Writer, McapWriter, dict[str, Connection]]:
        with one_line_errors(self.path, "cannot create recording"):
            writer = new_bag_writer(self.path, self.clock_offset_ns)
        try:
            storage = mcap_storage(writer)
            if not try_lock_exclusive(storage.bio):
                raise CamservoError(f"{self.path}: another process is writing this recording")
            connections = add_standard_connections(writer, self.robots)
            # The schemas and channels wait in the first chunk; the offset goes first, so
            # that a recording killed at any time still has it (recording_recover).
            storage.bio.write(clock_metadata_record(self.clock_offset_ns))
            storage.bio.flush()  # the file header: a recording killed now is still MCAP
        except BaseException:
            writer.abort()
            raise
        return writer, storage, connections

    def write_frame(self, frame: Frame) -> None:
        """Record one frame as a JPEG CompressedImage stamped with its capture time."""
        with one_line_errors(self.path, "cannot record frame"):
            t_ns, raw = encode_frame(frame, self._jpeg_quality, self.clock_offset_ns)
            with self._lock:
                self._write(IMAGE_TOPIC, t_ns, raw)
                self._frame_stamps_ns.append(t_ns)

    def write_command(self, t_s: float, twist: Twist, robot: str | None = None) -> None:
        """Record the velocity command the loop sent at t_s (to robot, of several)."""
        with one_line_errors(self.path, "cannot record command"):
            topic = robot_topic(CMD_VEL_TOPIC, robot)
            self._write(topic, *encode_command(t_s, twist, self.clock_offset_ns))

    def write_truth(self, truth: GroundTruth) -> None:
        """Record the simulator's ground truth for one frame."""
        with one_line_errors(self.path, "cannot record truth"):
            self._write(TRUTH_TOPIC, *encode_truth(truth, self.clock_offset_ns))

    def write_detection(
        self, t_s: float, box: Box | None, score: float = 0.0, *, pose: RobotPose | None = None
    ) -> None:
        """Record the robot's detected box in the frame stamped t_s (None: not found), and
        the frame's annotations: the box, pose's heading when given, geofence and path."""
        with one_line_errors(self.path, "cannot record detection"):
            t_ns = t_s_to_ns(t_s, self.clock_offset_ns)
            seen = pose if pose is not None else box
            annotations = ann.encode_annotations(seen, t_ns, **self._overlay)
            detections = ann.encode_detections(seen, t_ns, IMAGE_FRAME_ID, score)
            with self._lock:
                self._write(DETECTION_TOPIC, t_ns, encode_detection(t_ns, box, score))
                self._write(ann.ANNOTATIONS_TOPIC, t_ns, annotations)
                self._write(ann.DETECTIONS_TOPIC, t_ns, detections)

    def write_published(
        self,
        stamp_ns: int,
        twist: Twist,
        why: str,
        *,
        sim_time: bool = False,
        robot: str | None = None,
    ) -> None:
        """Record one command a robot link published (a PublishListener's call): stamp_ns
        is wall-clock ROS time, or with sim_time on the camera's clock. Once the recording
        is closed it is dropped: a link outlives the recording and keeps stopping."""
        if why not in PUBLISH_REASONS:
            raise CamservoError(f"{self.path}: unknown publish reason {why!r}")
        t_ns = int(stamp_ns) + (self.clock_offset_ns if sim_time else 0)
        with one_line_errors(self.path, "cannot record published command"), self._lock:
            if self._closed:
                return
            self._write(robot_topic(PUBLISHED_TOPIC, robot), *encode_command_ns(t_ns, twist))
            self._write(robot_topic(PUBLISHED_REASON_TOPIC, robot), t_ns, encode_reason(why))

    def listen(self, robot: RobotLink, name: str | None = None) -> None:
        """Record every command robot (name, of several) publishes from now until this
        recording closes."""

        def listener(stamp_ns: int, twist: Twist, why: str) -> None:
            self.write_published(stamp_ns, twist, why, sim_time=robot.sim_time, robot=name)

        robot.published_listener = listener
        self._links.append(robot)

    def _write(self, topic: str, t_ns: int, raw: bytes) -> None:
        with self._lock:
            if self._closed:
                raise CamservoError(f"{self.path}: recording is closed, cannot write to it")
            self._writer.write(self._connections[topic], t_ns, raw)
            self._unflushed += 1
            last = self._last_flush_ns
            if last is None or abs(t_ns - last) >= self._flush_interval_ns:
                self.flush()
                self._last_flush_ns = t_ns

    def flush(self) -> None:
        """Write everything recorded so far to the file as complete MCAP records."""
        with self._lock:
            if self._closed or not self._unflushed:
                return
            self._storage.close_chunk()
            self._storage.bio.flush()
            self._unflushed = 0

    def close(self) -> None:
        """Finish the bag (index, metadata.yaml) and write the frame index sidecar."""
        for robot in self._links:
            robot.published_listener = None
        with self._lock:
            if self._closed:
                return
            self._closed = True
            with one_line_errors(self.path, "cannot finish recording"):
                self._writer.close()
                write_frame_index(self.path, self._frame_stamps_ns)


class Recording(ClosedOnExit):
    """Reads a session recording; recovers it first if it was killed while recording.

    Frames are addressed by their position in the bag (Frame.index) or by time. Random
    access reads only the MCAP chunk that holds the frame, using the frame index sidecar
    (or one pass over the image timestamps when it is missing).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.recovered_messages: int | None = None
        """Messages salvaged when opening recovered a killed recording, else None."""
        self._check_is_bag_dir()
        if not (self.path / METADATA_FILENAME).exists():
            self.recovered_messages = recover_recording(self.path)
        self._reader = self._open_reader()
        try:
            with one_line_errors(self.path, "damaged metadata"):
                self.clock_offset_ns = clock_offset_from(custom_data(self._reader))
            """Wall-clock ROS time minus the camera clock in ns (0: a version 1 recording)."""
            self._connections = self._find_connections()
            self._stamps_ns = self._load_frame_stamps()
        except BaseException:
            self._reader.close()
            raise
        self._times_s = (self._stamps_ns - self.clock_offset_ns).astype(np.float64) / 1e9
        self._times_s.flags.writeable = False
        self.unreadable: dict[int, str] = {}
        """Frames found unreadable so far (position: why); `unreadable_note` says it."""

    def _check_is_bag_dir(self) -> None:
        if not self.path.exists():
            raise CamservoError(f"{self.path}: no such recording")
        if not self.path.is_dir():
            raise CamservoError(
                f"{self.path}: not a recording (expected a rosbag2 bag directory, got a file)"
            )

    def _open_reader(self) -> Reader:
        with one_line_errors(self.path, "damaged or unreadable bag"):
            reader = Reader(self.path)
            reader.open()
        return reader

    def _find_connections(self) -> dict[str, Connection]:
        found: dict[str, Connection] = {}
        for conn in self._reader.connections:
            expected = topic_msgtype(conn.topic)
            if expected is None:
                continue
            if conn.msgtype != expected:
                raise CamservoError(
                    f"{self.path}: topic {conn.topic} has type {conn.msgtype}, expected {expected}"
                )
            found.setdefault(conn.topic, conn)
        if IMAGE_TOPIC not in found:
            raise CamservoError(f"{self.path}: not a camservo recording (no {IMAGE_TOPIC} topic)")
        return found

    def _load_frame_stamps(self) -> np.ndarray:
        conn = self._connections[IMAGE_TOPIC]
        stamps = read_frame_index(self.path, conn.msgcount)
        if stamps is None:
            with one_line_errors(self.path, "damaged recording"):
                stamps = np.array([t for _, t, _ in self._messages(IMAGE_TOPIC)], dtype=np.int64)
        return stamps

    def _reading(self) -> contextlib.AbstractContextManager[None]:
        return one_line_errors(self.path, "damaged recording")

    def _messages(
        self, topic: str, start_ns: int | None = None, stop_ns: int | None = None
    ) -> Generator[tuple[Connection, int, bytes], None, None]:
        """Raw messages of one topic; rosbags reads only the chunks overlapping the range."""
        if not self._reader.is_open:
            raise CamservoError(f"{self.path}: recording is closed")
        conn = self._connections.get(topic)
        if conn is None:  # never pass no connections: rosbags would read every topic
            return
        yield from self._reader.messages(connections=[conn], start=start_ns, stop=stop_ns)

    def __len__(self) -> int:
        return len(self._stamps_ns)

    @property
    def times_s(self) -> np.ndarray:
        """Capture times of all frames in bag order (read-only), quantized to 1 ns, on the
        camera's clock (the bag's stamps less clock_offset_ns)."""
        return self._times_s

    def frame(self, i: int) -> Frame:
        """The frame at position i in the bag; negative i counts from the end."""
        i = self._position(i)
        t_ns = int(self._stamps_ns[i])
        # Frames can share a timestamp: pick the right one among those at t_ns.
        rank = i - int(np.searchsorted(self._stamps_ns, t_ns, side="left"))
        with (
            self._reading(),
            contextlib.closing(self._messages(IMAGE_TOPIC, t_ns, t_ns + 1)) as msgs,
        ):
            for k, (_, _, raw) in enumerate(msgs):
                if k == rank:
                    return self._decoded(raw, t_ns, i)
        raise CamservoError(f"{self.path}: frame {i} is in the index but not in the bag")

    def _decoded(self, raw: bytes, t_ns: int, i: int) -> Frame:
        """Frame i; UnreadableFrameError when it is damaged, a refusal of the whole
        recording when too many of its frames are."""
        try:
            return decode_frame(raw, t_ns, i, self.clock_offset_ns)
        except UnreadableFrameError as exc:
            self.unreadable[i] = str(exc)
            limit = max(UNREADABLE_SKIPPED_ANYWAY, int(MAX_UNREADABLE_SHARE * len(self)))
            if len(self.unreadable) > limit:
                raise CamservoError(
                    f"{self.path}: {len(self.unreadable)} of its {len(self)} frames are "
                    f"unreadable, more than {limit} ({MAX_UNREADABLE_SHARE:.0%}): the copy is "
                    "damaged; record it again"
                ) from None
            raise UnreadableFrameError(f"{self.path}: frame {i} is unreadable: {exc}") from None

    def unreadable_note(self) -> str | None:
        """One line on the frames found unreadable and skipped so far; None if none were."""
        if not self.unreadable:
            return None
        bad = sorted(self.unreadable)
        listed = ", ".join(str(i) for i in bad[:10]) + (", ..." if len(bad) > 10 else "")
        why = "; ".join(sorted(set(self.unreadable.values())))
        return (
            f"{len(bad)} of the {len(self)} frames of recording {str(self.path)!r} were "
            f"unreadable and skipped (frames {listed}: {why})"
        )

    def _position(self, i: int) -> int:
        n = len(self)
        i = operator.index(i)
        if not -n <= i < n:
            raise FrameIndexError(f"{self.path}: frame index {i} out of range ({n} frames)")
        return i + n if i < 0 else i

    def frame_at(self, t_s: float) -> Frame:
        """The latest frame captured at or before t_s."""
        if math.isnan(t_s):
            raise FrameIndexError(f"{self.path}: frame_at needs a time, got {t_s!r}")
        i = int(np.searchsorted(self._times_s, t_s, side="right")) - 1
        if i < 0:
            first = f"the first frame is at {self._times_s[0]:.9g} s" if len(self) else "no frames"
            raise FrameIndexError(f"{self.path}: no frame at or before {t_s:.9g} s ({first})")
        return self.frame(i)

    def iter_frames(self, first: int = 0, last: int | None = None) -> Iterator[Frame]:
        """The frames first to last (default: all) in bag order, read sequentially; the
        unreadable ones are skipped (`unreadable`), too many refused."""
        if not len(self):
            return
        first = self._position(first)
        last = len(self) - 1 if last is None else self._position(last)
        if last < first:
            return
        start_ns, stop_ns = int(self._stamps_ns[first]), int(self._stamps_ns[last]) + 1
        # Frames can share a timestamp: count positions from the first one at start_ns.
        position = int(np.searchsorted(self._stamps_ns, start_ns, side="left"))
        msgs = self._messages(IMAGE_TOPIC, start_ns, stop_ns)
        with self._reading(), contextlib.closing(msgs):
            for i, (_, t_ns, raw) in enumerate(msgs, position):
                if i < first:
                    continue
                if i > last:
                    break
                try:
                    frame = self._decoded(raw, t_ns, i)
                except UnreadableFrameError:
                    continue
                yield frame

    def commands(self, robot: str | None = None) -> list[tuple[float, Twist]]:
        """All velocity commands (to robot, of several) as (t_s, twist), in time order."""
        with self._reading():
            msgs = self._messages(robot_topic(CMD_VEL_TOPIC, robot))
            return [decode_command(raw, self.clock_offset_ns) for _, _, raw in msgs]

    def published_commands(self, robot: str | None = None) -> list[PublishedCommand]:
        """Every command the robot link (robot's, of several) published, in time order
        (empty for a link not listened to, or a recording made before they were)."""
        offset, sent = self.clock_offset_ns, robot_topic(PUBLISHED_TOPIC, robot)
        reasons = robot_topic(PUBLISHED_REASON_TOPIC, robot)
        with self._reading():
            twists = [decode_command(raw, offset) for _, _, raw in self._messages(sent)]
            whys = [decode_reason(raw) for _, _, raw in self._messages(reasons)]
        if len(whys) != len(twists):  # a kill between the pair: the reason is unknown
            whys = (whys + ["unknown"] * len(twists))[: len(twists)]
        return [PublishedCommand(t, tw, why) for (t, tw), why in zip(twists, whys, strict=True)]

    def truths(self) -> list[GroundTruth]:
        """All ground-truth records, in time order (empty for real-camera recordings)."""
        with self._reading():
            msgs = self._messages(TRUTH_TOPIC)
            return [decode_truth(raw, self.clock_offset_ns) for _, _, raw in msgs]

    def detections(self, robot: str | None = None) -> list[tuple[float, Box | None, float]]:
        """(frame time, box or None, score) as the pipeline detected the robot (robot, of
        several), in time order."""
        with self._reading():
            msgs = self._messages(robot_topic(DETECTION_TOPIC, robot))
            return [decode_detection(raw, self.clock_offset_ns) for _, _, raw in msgs]

    def close(self) -> None:
        if self._reader.is_open:
            self._reader.close()

"""Session recordings: camera frames, velocity commands and simulator truth in one bag.

A recording is a rosbag2 bag in MCAP storage (see recording_format for topics and types),
so Foxglove and `ros2 bag` open it directly. `Recorder` writes one and survives SIGKILL:
it flushes a complete MCAP chunk to disk every flush_interval_s of stamped time, and
`Recording` salvages a killed recording (`recover_recording`) before reading it.
`Recording` reads frames by index or time without decoding the whole bag, and finds the
frames whose bytes were damaged (recording_format: each frame carries a checksum).
"""

from __future__ import annotations

import contextlib
import math
import operator
from collections.abc import Generator, Iterator
from pathlib import Path

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

from camservo.errors import CamservoError
from camservo.io.base import ClosedOnExit
from camservo.io.recording_format import (
    CMD_VEL_TOPIC,
    DETECTION_TOPIC,
    FRAME_INDEX_FILENAME,
    IMAGE_TOPIC,
    METADATA_FILENAME,
    TOPIC_MSGTYPES,
    TRUTH_TOPIC,
    UnreadableFrameError,
    add_standard_connections,
    camservo_typestore,
    decode_command,
    decode_detection,
    decode_frame,
    decode_truth,
    encode_command,
    encode_detection,
    encode_frame,
    encode_truth,
    new_bag_writer,
    ns_to_t_s,
    read_frame_index,
    write_frame_index,
)
from camservo.io.recording_recover import recover_recording, try_lock_exclusive
from camservo.truth import GroundTruth
from camservo.types import Box, Frame, Twist

__all__ = [
    "CMD_VEL_TOPIC",
    "DETECTION_TOPIC",
    "FRAME_INDEX_FILENAME",
    "IMAGE_TOPIC",
    "TRUTH_TOPIC",
    "FrameIndexError",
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


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


@contextlib.contextmanager
def _one_line_errors(path: Path, doing: str) -> Iterator[None]:
    """Re-raise anything the libraries raise as a one-line CamservoError naming path."""
    try:
        yield
    except CamservoError as exc:
        if str(exc).startswith(f"{path}: "):
            raise
        raise CamservoError(f"{path}: {_one_line(exc)}") from exc
    except Exception as exc:
        raise CamservoError(f"{path}: {doing} ({_one_line(exc)})") from exc


def mcap_storage(writer: Writer) -> McapWriter:
    """The MCAP storage inside a rosbags Writer, checked for the internals we rely on.

    rosbags buffers a chunk in memory and has no public flush, so kill-safety needs its
    McapWriter's close_chunk() and bio (checked against rosbags 0.11.9). Raise loudly if an
    upgrade moved them rather than silently losing the kill-safety.
    """
    storage = getattr(writer, "storage", None)
    ok = (
        isinstance(storage, McapWriter)
        and callable(getattr(storage, "close_chunk", None))
        and callable(getattr(getattr(storage, "bio", None), "flush", None))
    )
    if not ok:
        raise AssertionError(
            "rosbags internals changed: Writer.storage is no longer an McapWriter with "
            "close_chunk() and bio; camservo.io.recording cannot flush for kill-safety"
        )
    assert isinstance(storage, McapWriter)
    return storage


class Recorder(ClosedOnExit):
    """Writes a session recording to a new bag directory at path.

    Kill-safe: whenever the stamped time has advanced by flush_interval_s since the last
    flush (and on the first message), the pending chunk is closed and written to the
    file, so a SIGKILL loses at most about flush_interval_s of data.
    """

    def __init__(
        self, path: Path, *, jpeg_quality: int = 90, flush_interval_s: float = 1.0
    ) -> None:
        self.path = Path(path)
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
        self._writer, self._storage, self._connections = self._open()
        self._frame_stamps_ns: list[int] = []
        self._last_flush_ns: int | None = None
        self._unflushed = 0
        self._closed = False

    def _open(self) -> tuple[Writer, McapWriter, dict[str, Connection]]:
        with _one_line_errors(self.path, "cannot create recording"):
            writer = new_bag_writer(self.path)
        try:
            storage = mcap_storage(writer)
            if not try_lock_exclusive(storage.bio):
                raise CamservoError(f"{self.path}: another process is writing this recording")
            connections = add_standard_connections(writer)
            storage.bio.flush()  # the file header: a recording killed now is still MCAP
        except BaseException:
            writer.abort()
            raise
        return writer, storage, connections

    def write_frame(self, frame: Frame) -> None:
        """Record one frame as a JPEG CompressedImage stamped with its capture time."""
        with _one_line_errors(self.path, "cannot record frame"):
            t_ns, raw = encode_frame(frame, self._jpeg_quality)
            self._write(IMAGE_TOPIC, t_ns, raw)
        self._frame_stamps_ns.append(t_ns)

    def write_command(self, t_s: float, twist: Twist) -> None:
        """Record the velocity command sent at t_s."""
        with _one_line_errors(self.path, "cannot record command"):
            self._write(CMD_VEL_TOPIC, *encode_command(t_s, twist))

    def write_truth(self, truth: GroundTruth) -> None:
        """Record the simulator's ground truth for one frame."""
        with _one_line_errors(self.path, "cannot record truth"):
            self._write(TRUTH_TOPIC, *encode_truth(truth))

    def write_detection(self, t_s: float, box: Box | None, score: float = 0.0) -> None:
        """Record the robot's detected box in the frame stamped t_s (None: not found)."""
        with _one_line_errors(self.path, "cannot record detection"):
            self._write(DETECTION_TOPIC, *encode_detection(t_s, box, score))

    def _write(self, topic: str, t_ns: int, raw: bytes) -> None:
        if self._closed:
            raise CamservoError(f"{self.path}: recording is closed, cannot write to it")
        self._writer.write(self._connections[topic], t_ns, raw)
        self._unflushed += 1
        due = self._last_flush_ns is None or t_ns - self._last_flush_ns >= self._flush_interval_ns
        if due:
            self.flush()
            self._last_flush_ns = t_ns

    def flush(self) -> None:
        """Write everything recorded so far to the file as complete MCAP records."""
        if self._closed or not self._unflushed:
            return
        self._storage.close_chunk()
        self._storage.bio.flush()
        self._unflushed = 0

    def close(self) -> None:
        """Finish the bag (index, metadata.yaml) and write the frame index sidecar."""
        if self._closed:
            return
        self._closed = True
        with _one_line_errors(self.path, "cannot finish recording"):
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
            self._connections = self._find_connections()
            self._stamps_ns = self._load_frame_stamps()
        except BaseException:
            self._reader.close()
            raise
        self._times_s = ns_to_t_s(self._stamps_ns.astype(np.float64))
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
        with _one_line_errors(self.path, "damaged or unreadable bag"):
            reader = Reader(self.path)
            reader.open()
        return reader

    def _find_connections(self) -> dict[str, Connection]:
        found: dict[str, Connection] = {}
        for conn in self._reader.connections:
            expected = TOPIC_MSGTYPES.get(conn.topic)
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
            with _one_line_errors(self.path, "damaged recording"):
                stamps = np.array([t for _, t, _ in self._messages(IMAGE_TOPIC)], dtype=np.int64)
        return stamps

    def _reading(self) -> contextlib.AbstractContextManager[None]:
        return _one_line_errors(self.path, "damaged recording")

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
        """Capture times of all frames in bag order (read-only), quantized to 1 ns."""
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
            return decode_frame(raw, t_ns, i)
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

    def commands(self) -> list[tuple[float, Twist]]:
        """All velocity commands as (t_s, twist), in time order."""
        with self._reading():
            return [decode_command(raw) for _, _, raw in self._messages(CMD_VEL_TOPIC)]

    def truths(self) -> list[GroundTruth]:
        """All ground-truth records, in time order (empty for real-camera recordings)."""
        with self._reading():
            return [decode_truth(raw) for _, _, raw in self._messages(TRUTH_TOPIC)]

    def detections(self) -> list[tuple[float, Box | None, float]]:
        """(frame time, box or None, score) as the pipeline detected the robot, in time order."""
        with self._reading():
            return [decode_detection(raw) for _, _, raw in self._messages(DETECTION_TOPIC)]

    def close(self) -> None:
        if self._reader.is_open:
            self._reader.close()

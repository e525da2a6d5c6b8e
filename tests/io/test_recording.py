"""Session recordings: round trip, random access, kill-safety and recovery, bad input."""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from camservo.errors import CamservoError
from camservo.io import recording
from camservo.io.annotations import ANNOTATIONS_TOPIC, DETECTIONS_TOPIC
from camservo.io.recording import (
    CMD_VEL_TOPIC,
    DETECTION_TOPIC,
    FRAME_INDEX_FILENAME,
    IMAGE_TOPIC,
    TRUTH_TOPIC,
    FrameIndexError,
    Recorder,
    Recording,
    UnreadableFrameError,
    camservo_typestore,
    recover_recording,
)
from camservo.io.recording_format import (
    PUBLISHED_REASON_TOPIC,
    PUBLISHED_TOPIC,
    decode_frame,
    encode_jpeg,
)
from camservo.truth import GroundTruth
from camservo.types import Box, Frame, Twist

SEED = 1234
DT_S = 0.1
JPEG_QUALITY = 90


def stamp_s(t_s: float) -> float:
    """t_s as a recording gives it back: bags keep nanoseconds."""
    return round(t_s * 1e9) / 1e9


def make_image(k: int) -> np.ndarray:
    """A seeded 64x48 test image; the SIGKILL child below uses the same formula."""
    return np.random.default_rng(SEED + k).integers(0, 256, (48, 64, 3), dtype=np.uint8)


def jpeg_round_trip(image_bgr: np.ndarray) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    assert ok
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)


def make_truth(k: int) -> GroundTruth:
    box = None if k % 3 == 0 else Box(1.0 + k, 2.0, 10.5 + k, 20.25)
    return GroundTruth(k, k * DT_S, 0.5 * k, -0.25 * k, 0.01 * k, 0.02 * k, box, 0.1 * (k % 10))


def stamped_truth(k: int) -> GroundTruth:
    truth = make_truth(k)
    return dataclasses.replace(truth, t_s=stamp_s(truth.t_s))


def write_session(rec: Recorder, n_frames: int, first: int = 0) -> None:
    for k in range(first, first + n_frames):
        rec.write_frame(Frame(make_image(k), k * DT_S, k))
        rec.write_command(k * DT_S + 0.05, Twist(0.01 * k, -0.02 * k))
        rec.write_truth(make_truth(k))


def assert_frame(frame: Frame, k: int) -> None:
    assert frame.index == k
    assert frame.t_s == stamp_s(k * DT_S)
    np.testing.assert_array_equal(frame.image_bgr, jpeg_round_trip(make_image(k)))


def assert_user_error(excinfo: pytest.ExceptionInfo[CamservoError], path: Path) -> None:
    message = str(excinfo.value)
    assert "\n" not in message
    assert str(path) in message


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "session"
    with Recorder(path, jpeg_quality=JPEG_QUALITY) as rec:
        write_session(rec, 30)
    return path


def test_round_trip(bag: Path) -> None:
    with Recording(bag) as rec:
        assert len(rec) == 30
        np.testing.assert_array_equal(rec.times_s, [stamp_s(k * DT_S) for k in range(30)])
        for k in range(30):
            assert_frame(rec.frame(k), k)
        expected_commands = [
            (stamp_s(k * DT_S + 0.05), Twist(0.01 * k, -0.02 * k)) for k in range(30)
        ]
        assert rec.commands() == expected_commands
        assert rec.truths() == [stamped_truth(k) for k in range(30)]
        assert rec.recovered_messages is None
    assert sorted(p.name for p in bag.iterdir()) == [
        FRAME_INDEX_FILENAME,
        "metadata.yaml",
        "session.mcap",
    ]


def test_iter_frames_and_random_order(bag: Path) -> None:
    order = np.random.default_rng(SEED).permutation(30)
    with Recording(bag) as rec:
        for k in order:
            assert_frame(rec.frame(int(k)), int(k))
        frames = list(rec.iter_frames())
    assert len(frames) == 30
    for k, frame in enumerate(frames):
        assert_frame(frame, k)


def test_negative_and_out_of_range_index(bag: Path) -> None:
    with Recording(bag) as rec:
        assert_frame(rec.frame(-1), 29)
        assert_frame(rec.frame(-30), 0)
        for i in (30, -31):
            with pytest.raises(FrameIndexError) as excinfo:
                rec.frame(i)
            assert isinstance(excinfo.value, IndexError)
            assert_user_error(excinfo, bag)


def test_frame_at(bag: Path) -> None:
    with Recording(bag) as rec:
        assert rec.frame_at(0.0).index == 0
        assert rec.frame_at(0.5).index == 5  # exactly a capture time
        assert rec.frame_at(0.549).index == 5
        assert rec.frame_at(0.5 - 1e-6).index == 4
        assert rec.frame_at(1e9).index == 29
        with pytest.raises(FrameIndexError) as excinfo:
            rec.frame_at(-0.001)
        assert_user_error(excinfo, bag)


def test_plain_rosbags_reader_opens_it(bag: Path) -> None:
    store = camservo_typestore()
    with Recording(bag) as rec:
        offset_ns = rec.clock_offset_ns
    with Reader(bag) as reader:
        topics = {name: (info.msgtype, info.msgcount) for name, info in reader.topics.items()}
        assert topics == {
            IMAGE_TOPIC: ("sensor_msgs/msg/CompressedImage", 30),
            CMD_VEL_TOPIC: ("geometry_msgs/msg/TwistStamped", 30),
            TRUTH_TOPIC: ("camservo_msgs/msg/SimTruth", 30),
            DETECTION_TOPIC: ("camservo_msgs/msg/RobotDetection", 0),
            PUBLISHED_TOPIC: ("geometry_msgs/msg/TwistStamped", 0),
            PUBLISHED_REASON_TOPIC: ("std_msgs/msg/String", 0),
            ANNOTATIONS_TOPIC: ("foxglove_msgs/msg/ImageAnnotations", 0),
            DETECTIONS_TOPIC: ("vision_msgs/msg/Detection2DArray", 0),
        }
        conn = next(c for c in reader.connections if c.topic == IMAGE_TOPIC)
        start = offset_ns + 300_000_000
        _, t_ns, raw = next(iter(reader.messages(connections=[conn], start=start)))
        msg = store.deserialize_cdr(raw, conn.msgtype)
    assert t_ns == start  # the log time and the header stamp: ROS time, on the wall clock
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(start, 1_000_000_000)
    assert (msg.header.frame_id, msg.format) == ("camera", "jpeg")
    metadata = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in metadata
    assert "version: 8" in metadata  # what rosbag2 before Jazzy can read


def test_the_mcap_library_reads_it_as_foxglove_would(bag: Path) -> None:
    with (bag / "session.mcap").open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 90
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        assert schemas["sensor_msgs/msg/CompressedImage"] == "ros2msg"
        topics = [channel.topic for _, channel, _ in reader.iter_messages()]
    assert topics.count(IMAGE_TOPIC) == 30


def test_missing_or_stale_sidecar_falls_back_to_a_scan(bag: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    (copy / FRAME_INDEX_FILENAME).unlink()
    with Recording(copy) as rec:
        assert len(rec) == 30
        assert_frame(rec.frame(17), 17)
    np.save(copy / FRAME_INDEX_FILENAME, np.arange(3, dtype=np.int64))
    with Recording(copy) as rec:
        assert len(rec) == 30
        assert_frame(rec.frame(-2), 28)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        (b"'shape': (30,), }", b"'shape': (30,, }"),  # tokenize.TokenError
        (b"(30,),", b"(9999999999999,)"),  # 73 TiB to allocate, MemoryError
    ],
)
def test_a_sidecar_with_a_damaged_header_falls_back_to_a_scan(
    bag: Path, tmp_path: Path, old: bytes, new: bytes
) -> None:
    """Found by tests/fuzz: numpy parses the header as Python, and a flipped byte there
    was a TokenError (or an allocation of terabytes) out of Recording()."""
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    index = copy / FRAME_INDEX_FILENAME
    assert old in index.read_bytes()
    index.write_bytes(index.read_bytes().replace(old, new))
    with Recording(copy) as rec:
        assert len(rec) == 30
        assert_frame(rec.frame(17), 17)


def test_frames_sharing_a_timestamp(tmp_path: Path) -> None:
    path = tmp_path / "dup"
    with Recorder(path) as rec:
        for k in range(4):
            rec.write_frame(Frame(make_image(k), 1.0, k))
    with Recording(path) as rec:
        assert [rec.frame(k).index for k in range(4)] == [0, 1, 2, 3]
        for k in range(4):
            expected = jpeg_round_trip(make_image(k))
            np.testing.assert_array_equal(rec.frame(k).image_bgr, expected)
        assert rec.frame_at(1.0).index == 3


def test_empty_recording(tmp_path: Path) -> None:
    path = tmp_path / "empty"
    Recorder(path).close()
    with Recording(path) as rec:
        assert len(rec) == 0
        assert rec.commands() == []
        assert rec.truths() == []
        with pytest.raises(FrameIndexError):
            rec.frame_at(1.0)
        with pytest.raises(FrameIndexError):
            rec.frame(0)


def test_recorder_refuses_an_existing_path(tmp_path: Path) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    for path in (tmp_path, text):
        with pytest.raises(CamservoError) as excinfo:
            Recorder(path)
        assert_user_error(excinfo, path)
    assert text.read_text() == "hello\n"


def test_recorder_rejects_bad_times_and_writes_after_close(tmp_path: Path) -> None:
    path = tmp_path / "bad"
    rec = Recorder(path)
    with pytest.raises(CamservoError) as excinfo:
        rec.write_command(-1.0, Twist())
    assert_user_error(excinfo, path)
    rec.close()
    rec.close()  # idempotent
    with pytest.raises(CamservoError) as excinfo:
        rec.write_frame(Frame(make_image(0), 0.0, 0))
    assert_user_error(excinfo, path)


def test_storage_guard_fails_loudly_when_rosbags_internals_change() -> None:
    class FakeWriter:
        storage = object()

    with pytest.raises(AssertionError, match="rosbags internals changed"):
        recording.mcap_storage(FakeWriter())  # type: ignore[arg-type]


def unfinished_copy(tmp_path: Path, n_frames: int, **kwargs: float) -> Path:
    """A copy of a recording taken while it is still open: what SIGKILL leaves behind."""
    path = tmp_path / "live"
    copy = tmp_path / "killed"
    with Recorder(path, jpeg_quality=JPEG_QUALITY, **kwargs) as rec:
        write_session(rec, n_frames)
        shutil.copytree(path, copy)
    assert not (copy / "metadata.yaml").exists()
    return copy


def test_data_reaches_the_file_before_close(tmp_path: Path) -> None:
    """Fails if a rosbags upgrade stops the per-second flush from reaching the disk."""
    copy = unfinished_copy(tmp_path, 25, flush_interval_s=1.0)
    with Recording(copy) as rec:
        # Flushes happen at frames 0, 10 and 20: frames 0..20 are on disk.
        assert len(rec) == 21
        assert rec.recovered_messages == 21 + 20 + 20  # frames, commands, truths
        assert_frame(rec.frame(20), 20)
        assert rec.truths() == [stamped_truth(k) for k in range(20)]
    assert sorted(p.name for p in copy.iterdir()) == [
        FRAME_INDEX_FILENAME,
        "killed.mcap",
        "metadata.yaml",
    ]
    with Recording(copy) as rec:  # a second open needs no recovery
        assert rec.recovered_messages is None and len(rec) == 21


def test_recovery_keeps_whole_chunks_of_a_torn_file(tmp_path: Path) -> None:
    copy = unfinished_copy(tmp_path, 35, flush_interval_s=1.0)
    mcap = copy / "live.mcap"  # named after the directory it was recorded in
    data = mcap.read_bytes()
    counts = []
    for cut in sorted({8, 30, len(data) // 3, len(data) // 2, len(data) - 5, len(data)}):
        torn = tmp_path / f"torn{cut}"
        torn.mkdir()
        (torn / f"torn{cut}.mcap").write_bytes(data[:cut])
        with Recording(torn) as rec:
            counts.append(len(rec))
            for k in range(len(rec)):
                assert_frame(rec.frame(k), k)
    assert counts == sorted(counts)
    assert counts[0] == 0 and counts[-1] == 31


def test_recorder_killed_before_any_message(tmp_path: Path) -> None:
    copy = unfinished_copy(tmp_path, 0)
    with Recording(copy) as rec:
        assert len(rec) == 0
        assert rec.recovered_messages == 0


def test_interrupted_recovery_restarts_from_the_partial_file(tmp_path: Path) -> None:
    copy = unfinished_copy(tmp_path, 15, flush_interval_s=1.0)
    (copy / "live.mcap").rename(copy / "live.mcap.partial")
    (copy / "killed.mcap").write_bytes(b"half a rewrite")
    (copy / ".recovering" / "killed").mkdir(parents=True)
    assert recover_recording(copy) == 11 + 10 + 10  # frames, commands, truths
    assert sorted(p.name for p in copy.iterdir()) == [
        FRAME_INDEX_FILENAME,
        "killed.mcap",
        "metadata.yaml",
    ]
    assert not (copy / ".recovering").exists()
    with Recording(copy) as rec:
        assert len(rec) == 11
        assert_frame(rec.frame(10), 10)


def test_a_live_recording_is_left_to_its_recorder(tmp_path: Path) -> None:
    path = tmp_path / "live"
    with Recorder(path, jpeg_quality=JPEG_QUALITY) as rec:
        write_session(rec, 15)
        with pytest.raises(CamservoError, match="still being recorded") as excinfo:
            Recording(path)
        assert_user_error(excinfo, path)
        assert [p.name for p in path.iterdir()] == ["live.mcap"]
        write_session(rec, 5, first=15)
    with Recording(path) as rec:
        assert len(rec) == 20
        assert_frame(rec.frame(-1), 19)


def test_recover_refuses_a_finished_recording(bag: Path) -> None:
    with pytest.raises(CamservoError) as excinfo:
        recover_recording(bag)
    assert_user_error(excinfo, bag)


CHILD = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    import numpy as np
    from camservo.io.recording import Recorder
    from camservo.types import Frame, Twist

    rec = Recorder(Path(sys.argv[1]), jpeg_quality={quality}, flush_interval_s=1.0)
    for k in range(100_000):
        image = np.random.default_rng({seed} + k).integers(0, 256, (48, 64, 3), dtype=np.uint8)
        rec.write_frame(Frame(image, k * {dt}, k))
        rec.write_command(k * {dt}, Twist(0.5, 0.25))
        print(k, flush=True)
        time.sleep(0.005)
    """
).format(quality=JPEG_QUALITY, seed=SEED, dt=DT_S)


def test_sigkill_mid_recording_keeps_all_but_the_last_second(tmp_path: Path) -> None:
    path = tmp_path / "killed"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None
    try:
        reported = []
        for line in child.stdout:
            reported.append(int(line))
            if reported[-1] >= 40:
                break
        os.kill(child.pid, signal.SIGKILL)
        rest, stderr = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    reported += [int(x) for x in rest.split()]
    assert child.returncode == -signal.SIGKILL, stderr
    assert reported and reported[-1] >= 40, stderr
    last = reported[-1]
    # Everything stamped up to one flush interval before the last reported write survives.
    must_keep = [k for k in range(last + 1) if k * DT_S <= (last - 10) * DT_S + 1e-9]
    with Recording(path) as rec:
        assert rec.recovered_messages is not None and rec.recovered_messages > 0
        assert len(rec) >= len(must_keep)
        for k in range(len(rec)):
            assert_frame(rec.frame(k), k)
        commands = rec.commands()
    assert len(commands) >= len(must_keep) - 1
    assert commands[0] == (0.0, Twist(0.5, 0.25))


@pytest.mark.parametrize(
    "make_bad",
    ["missing", "text_file", "empty_dir", "garbage_with_metadata", "truncated_finished"],
)
def test_bad_inputs_raise_one_line_errors(make_bad: str, bag: Path, tmp_path: Path) -> None:
    path = tmp_path / "bad"
    if make_bad == "text_file":
        path.write_text("not a bag\n")
    elif make_bad == "empty_dir":
        path.mkdir()
    elif make_bad in ("garbage_with_metadata", "truncated_finished"):
        shutil.copytree(bag, path)
        original = (path / "session.mcap").read_bytes()
        garbage = np.random.default_rng(SEED).bytes(4096)
        bad = garbage if make_bad == "garbage_with_metadata" else original[: len(original) // 2]
        (path / "session.mcap").write_bytes(bad)
    with pytest.raises(CamservoError) as excinfo:
        Recording(path)
    assert_user_error(excinfo, path)


def test_garbage_mcap_without_metadata_is_refused_and_left_alone(tmp_path: Path) -> None:
    path = tmp_path / "bad"
    path.mkdir()
    garbage = np.random.default_rng(SEED).bytes(4096)
    (path / "bad.mcap").write_bytes(garbage)
    with pytest.raises(CamservoError) as excinfo:
        Recording(path)
    assert_user_error(excinfo, path)
    assert [p.name for p in path.iterdir()] == ["bad.mcap"]
    assert (path / "bad.mcap").read_bytes() == garbage


def test_detections_round_trip(tmp_path):
    from camservo.types import Box

    path = tmp_path / "det"
    with Recorder(path) as rec:
        rec.write_detection(0.1, Box(1.0, 2.0, 30.0, 40.0), 0.9)
        rec.write_detection(0.2, None)
    with Recording(path) as rec:
        assert rec.detections() == [(0.1, Box(1.0, 2.0, 30.0, 40.0), 0.9), (0.2, None, 0.0)]


def damage(path: Path, frames: list[int]) -> None:
    """Flip one byte inside the JPEG of each of these frames, as a bad disk or copy would."""
    mcap = next(path.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    starts = [m.start() for m in re.finditer(rb"camservo crc32=", data)]
    for k in frames:
        data[starts[k] + 300] ^= 0x5A
    mcap.write_bytes(bytes(data))


def test_a_frame_with_flipped_bytes_is_named_skipped_and_never_decoded(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "session"
    with Recorder(path, jpeg_quality=JPEG_QUALITY) as rec:
        write_session(rec, 30)
    damage(path, [7])
    with Recording(path) as rec:
        with pytest.raises(UnreadableFrameError, match="frame 7 is unreadable: its bytes fail"):
            rec.frame(7)
        frames = list(rec.iter_frames())
        note = rec.unreadable_note()
    assert [f.index for f in frames] == [k for k in range(30) if k != 7]
    for frame in frames:
        assert_frame(frame, frame.index)
    assert note == (
        f"1 of the 30 frames of recording {str(path)!r} were unreadable and skipped "
        "(frames 7: its bytes fail their checksum)"
    )
    assert "Corrupt JPEG" not in capfd.readouterr().err


def test_too_many_damaged_frames_refuse_the_whole_recording(tmp_path: Path) -> None:
    path = tmp_path / "session"
    with Recorder(path, jpeg_quality=JPEG_QUALITY) as rec:
        write_session(rec, 30)
    damage(path, [3, 9, 10, 11])  # 4 of 30: past the 3 that are skipped anyway
    with Recording(path) as rec, pytest.raises(CamservoError) as excinfo:
        list(rec.iter_frames())
    assert "4 of its 30 frames are unreadable, more than 3 (5%)" in str(excinfo.value)
    assert_user_error(excinfo, path)


def test_a_frame_range_reads_only_its_frames(bag: Path) -> None:
    with Recording(bag) as rec:
        assert [f.index for f in rec.iter_frames(5, 9)] == [5, 6, 7, 8, 9]
        assert [f.index for f in rec.iter_frames(29)] == [29]
        assert list(rec.iter_frames(9, 5)) == []


def test_a_jpeg_without_the_checksum_still_reads_and_garbage_is_unreadable() -> None:
    image = make_image(0)
    types = camservo_typestore().types
    stamp = types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="camera")
    for data, ok in [(encode_jpeg(image, JPEG_QUALITY), True), (b"not a jpeg" * 10, False)]:
        msg = types["sensor_msgs/msg/CompressedImage"](
            header=header, format="jpeg", data=np.frombuffer(data, np.uint8)
        )
        raw = camservo_typestore().serialize_cdr(msg, "sensor_msgs/msg/CompressedImage")
        if ok:
            assert decode_frame(bytes(raw), 0, 0).image_bgr.shape == image.shape
        else:
            with pytest.raises(UnreadableFrameError, match="does not decode"):
                decode_frame(bytes(raw), 0, 0)

"""Recordings stamped in wall-clock ROS time, read back on the camera's clock; old
recordings (camera-clock stamps, no offset) still read."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from camservo.io.recording import Recorder, Recording
from camservo.io.recording_format import (
    CLOCK_OFFSET_KEY,
    FORMAT_KEY,
    IMAGE_TOPIC,
    add_standard_connections,
    encode_command,
    encode_frame,
    new_bag_writer,
    write_frame_index,
)
from camservo.io.recording_recover import recover_recording
from camservo.types import Frame, Twist

IMAGE = np.full((24, 32, 3), 128, np.uint8)


def write(path: Path, clock_s, times_s) -> Recorder:
    rec = Recorder(path, clock_s=clock_s)
    for k, t_s in enumerate(times_s):
        rec.write_frame(Frame(IMAGE, t_s, k))
        rec.write_command(t_s, Twist(0.1, 0.0))
    return rec


def log_times_ns(path: Path) -> list[int]:
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == IMAGE_TOPIC]
        return [t for _, t, _ in reader.messages(connections=conns)]


def test_a_real_run_is_stamped_at_its_capture_time_on_the_wall_clock(tmp_path):
    now = time.monotonic()
    wall_ns = time.time_ns()
    with write(tmp_path / "r", time.monotonic, [now - 0.5, now, now + 0.25]):
        pass
    stamps = log_times_ns(tmp_path / "r")
    assert abs(stamps[1] - wall_ns) < 50_000_000  # captured "now": now on the wall clock
    assert np.diff(stamps).tolist() == [500_000_000, 250_000_000]  # one offset: monotonic
    with Recording(tmp_path / "r") as rec:
        expected = [round(t * 1e9) / 1e9 for t in (now - 0.5, now, now + 0.25)]
        assert rec.times_s == pytest.approx(expected, abs=1e-9)  # the camera's clock
        assert rec.frame_at(now + 0.1).index == 1
        assert rec.commands()[2][0] == rec.times_s[2]


def test_a_simulated_run_starts_at_the_wall_clock_time_it_was_recorded(tmp_path):
    before_ns = time.time_ns()
    with write(tmp_path / "s", lambda: 0.0, [0.0, 0.1, 0.2]) as rec:
        offset_ns = rec.clock_offset_ns
    after_ns = time.time_ns()
    stamps = log_times_ns(tmp_path / "s")
    assert before_ns <= stamps[0] <= after_ns  # sim time 0 + the wall time it started
    assert stamps[2] - stamps[0] == 200_000_000
    with Recording(tmp_path / "s") as rec:
        assert rec.clock_offset_ns == offset_ns
        assert rec.times_s.tolist() == [0.0, 0.1, 0.2]
        assert rec.frame(2).t_s == 0.2
        assert [t for t, _ in rec.commands()] == [0.0, 0.1, 0.2]
    assert "starting_time" in (tmp_path / "s" / "metadata.yaml").read_text()
    assert f"{CLOCK_OFFSET_KEY}: '{offset_ns}'" in (tmp_path / "s" / "metadata.yaml").read_text()


def test_the_mcap_file_alone_carries_the_offset(tmp_path):
    with write(tmp_path / "m", lambda: 0.0, [0.0]) as rec:
        offset_ns = rec.clock_offset_ns
    with (tmp_path / "m" / "m.mcap").open("rb") as f:
        found = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert str(offset_ns) in found["rosbag2"]["serialized_metadata"]


def test_a_killed_recording_keeps_its_offset(tmp_path):
    path, copy = tmp_path / "k", tmp_path / "copy"
    with write(path, lambda: 0.0, [0.0, 0.1, 0.2, 1.5]) as rec:  # flushed at 0 and 1.5 s
        offset_ns = rec.clock_offset_ns
        shutil.copytree(path, copy)  # as a SIGKILL leaves it: no metadata.yaml, no summary
    assert not (copy / "metadata.yaml").exists()
    recover_recording(copy)
    with Recording(copy) as back:
        assert back.clock_offset_ns == offset_ns
        assert back.times_s.tolist() == [0.0, 0.1, 0.2, 1.5]


def test_an_old_recording_stamped_on_the_camera_clock_still_reads(tmp_path):
    """What the Recorder wrote before format 2: camera-clock stamps, no offset."""
    path = tmp_path / "old"
    writer = new_bag_writer(path)
    writer.set_custom_data(FORMAT_KEY, "1")
    del writer.custom_data[CLOCK_OFFSET_KEY]
    conns = add_standard_connections(writer)
    stamps = []
    for k in range(3):
        t_ns, raw = encode_frame(Frame(IMAGE, 5.0 + 0.1 * k, k), 90)
        writer.write(conns[IMAGE_TOPIC], t_ns, raw)
        writer.write(conns["/cmd_vel"], *encode_command(5.0 + 0.1 * k, Twist(0.2, 0.1)))
        stamps.append(t_ns)
    writer.close()
    write_frame_index(path, stamps)
    assert CLOCK_OFFSET_KEY not in (path / "metadata.yaml").read_text()
    with Recording(path) as rec:
        assert rec.clock_offset_ns == 0
        assert rec.times_s.tolist() == [5.0, 5.1, 5.2]
        assert rec.frame_at(5.15).index == 1
        assert rec.commands()[0] == (5.0, Twist(0.2, 0.1))
        assert rec.published_commands() == []

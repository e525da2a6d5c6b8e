"""Fuzz a recording folder: a tiny valid recording, its bytes then flipped, cut,
inserted or overwritten (the bag, its metadata.yaml, its frame index), its metadata or
index sometimes gone (so that opening it recovers it as a killed recording).

Opening and reading it all is either refused in one line (CamservoError, an unreadable
frame included) or gives back frames that are the recorded pictures, never a damaged one."""

from __future__ import annotations

import hashlib
import shutil

import pytest
from hypothesis import given
from hypothesis import strategies as st

from camservo.errors import CamservoError
from camservo.io.recording import FRAME_INDEX_FILENAME, Recording, UnreadableFrameError
from camservo.io.recording_format import METADATA_FILENAME
from fuzz.kit import damaged_bytes, fuzz, one_line, refused_or_done, write_spin_recording

FRAMES = 8


def digest(frame) -> str:
    return hashlib.sha1(frame.image_bgr.tobytes()).hexdigest()


class Recorded:
    """The files of a valid recording by name, and the digests of its frames' pictures;
    named in one word in hypothesis's reports (its bytes would fill pages)."""

    def __init__(self, files: dict[str, bytes], pictures: set[str]) -> None:
        self.files, self.pictures = files, pictures

    def __repr__(self) -> str:
        return f"Recorded({sorted(self.files)})"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("recorded") / "bag"
    write_spin_recording(path, frames=FRAMES, wh=(32, 24), extras=True)
    with Recording(path) as rec:
        pictures = {digest(f) for f in rec.iter_frames()}
    return Recorded({p.name: p.read_bytes() for p in path.iterdir()}, pictures)


@st.composite
def damage(draw, files: dict[str, bytes]):
    """{file name: its bytes, None: removed} for a damaged copy of the recording."""
    names = sorted(files)
    damaged = dict(files)
    for name in draw(st.lists(st.sampled_from(names), min_size=1, max_size=2, unique=True)):
        damaged[name] = draw(damaged_bytes(files[name]))
    for name in (METADATA_FILENAME, FRAME_INDEX_FILENAME):
        if draw(st.integers(0, 3)) == 0:
            damaged[name] = None
    return damaged


def read_everything(rec: Recording, pictures: set[str], at_s: float) -> None:
    """Every way to read the recording; only designed errors, only recorded pictures."""
    frames = list(rec.iter_frames())
    for i in range(len(rec)):
        try:
            frames.append(rec.frame(i))
        except UnreadableFrameError as err:
            one_line(err)
    frames.append(refused_or_done(rec.frame_at, at_s))
    assert {digest(f) for f in frames if f is not None} <= pictures, "a damaged picture came out"
    assert len(rec.times_s) == len(rec)
    for read in (rec.commands, rec.truths, rec.detections, rec.unreadable_note):
        refused_or_done(read)


@fuzz(200)
@given(data=st.data(), at_s=st.floats(-1, 2))
def test_a_damaged_recording_is_refused_in_one_line_or_gives_only_recorded_pictures(
    recorded, fuzz_dir, data, at_s
):
    files, pictures = recorded.files, recorded.pictures
    bag = fuzz_dir / "bag"
    shutil.rmtree(bag, ignore_errors=True)
    bag.mkdir()
    for name, content in data.draw(damage(files)).items():
        if content is not None:
            (bag / name).write_bytes(content)
    rec = refused_or_done(Recording, bag)
    if rec is None:
        return
    with rec:
        try:
            read_everything(rec, pictures, at_s)
        except CamservoError as err:  # too many unreadable frames: the recording refused
            one_line(err)

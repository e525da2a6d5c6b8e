"""`track` sees every frame of footage with no robot and writes one pose per frame, to a
CSV and to an MCAP whose annotations decode."""

import csv
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from camservo.errors import CamservoError
from camservo.events import Result
from camservo.io.annotations import ANNOTATIONS_TOPIC, DETECTIONS_TOPIC
from camservo.io.recording_format import IMAGE_TOPIC
from camservo.paths import DeploymentPaths
from camservo.perception.track import CSV_COLUMNS, TrackOptions, track
from camservo.types import Box, RobotPose

W, H, FPS = 96, 64, 25.0


class StandIn:
    """Finds the bright square drawn in each frame; every fourth frame it is not drawn."""

    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen.clear()

    def observe(self, frame):
        self.seen.append(frame.index)
        mask = frame.image_bgr[:, :, 1] > 128
        if not mask.any():
            return None
        vs, us = np.nonzero(mask)
        box = Box(float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1))
        u, v = box.centre_px
        return RobotPose(u, v, 0.1 * frame.index, box, frame.t_s, 0.9, 0.7)


def picture(i):
    img = np.zeros((H, W, 3), np.uint8)
    if i % 4 != 3:
        u = 10 + 4 * i
        img[20:40, u : u + 16] = 255
    return img


def write_mp4(path, n):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), FPS, (W, H))
    for i in range(n):
        out.write(picture(i))
    out.release()
    return path


def run(tmp_path, source, **options):
    events = []
    summary = track(
        DeploymentPaths(tmp_path),
        str(source),
        tmp_path / "out" / "poses",
        TrackOptions(**options),
        events.append,
        perception=StandIn(),
    )
    return summary, events


def read_bag(path):
    with AnyReader([path]) as reader:  # the bag's own definitions decode it
        by_topic = {}
        for conn, t_ns, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(
                (t_ns, reader.deserialize(raw, conn.msgtype))
            )
    return by_topic


def test_every_frame_of_a_video_gets_one_pose_row_and_one_annotation(tmp_path):
    summary, events = run(tmp_path, write_mp4(tmp_path / "clip.mp4", 10), start_s=2.0)
    assert summary.frames == 10 and summary.found == 8 and summary.dropped == 0
    with summary.csv_path.open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert [int(r["frame_index"]) for r in rows] == list(range(10))
    assert [r["found"] for r in rows] == ["1", "1", "1", "0"] * 2 + ["1", "1"]
    assert float(rows[1]["t_s"]) == pytest.approx(2.0 + 1 / FPS)
    assert float(rows[1]["box_u1_px"]) == 14.0 and rows[3]["u_px"] == ""
    bag = read_bag(summary.bag_path)
    assert {k: len(v) for k, v in bag.items()} == {
        IMAGE_TOPIC: 10,
        ANNOTATIONS_TOPIC: 10,
        DETECTIONS_TOPIC: 10,
    }
    stamps = [t for t, _ in bag[IMAGE_TOPIC]]
    assert [t for t, _ in bag[ANNOTATIONS_TOPIC]] == stamps == [t for t, _ in bag[DETECTIONS_TOPIC]]
    assert stamps[1] == round((2.0 + 1 / FPS) * 1e9)
    result = [e for e in events if isinstance(e, Result)][-1]
    assert result.figures["frames"] == 10 and result.figures["dropped"] == 0
    assert result.figures["found_fraction"] == pytest.approx(0.8)


def test_the_annotations_draw_the_box_and_the_heading(tmp_path):
    summary, _ = run(tmp_path, write_mp4(tmp_path / "clip.mp4", 4))
    bag = read_bag(summary.bag_path)
    _, seen = bag[ANNOTATIONS_TOPIC][2]
    box, arrow = seen.points
    assert box.type == 2 and [(p.x, p.y) for p in box.points] == [
        (18.0, 20.0),
        (34.0, 20.0),
        (34.0, 40.0),
        (18.0, 40.0),
    ]
    assert arrow.type == 4 and (arrow.points[0].x, arrow.points[0].y) == (26.0, 30.0)
    assert seen.texts[0].text == f"{math.degrees(0.2):.0f} deg, conf 0.70"
    _, detections = bag[DETECTIONS_TOPIC][2]
    (d,) = detections.detections
    assert (d.bbox.center.position.x, d.bbox.size_x, d.bbox.size_y) == (26.0, 16.0, 20.0)
    assert d.bbox.center.theta == pytest.approx(0.2)
    assert d.results[0].hypothesis.score == pytest.approx(0.9)
    _, unseen = bag[ANNOTATIONS_TOPIC][3]
    assert unseen.points == [] and bag[DETECTIONS_TOPIC][3][1].detections == []


def test_an_image_folder_is_tracked_image_by_image(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(6):
        cv2.imwrite(str(folder / f"{i:04d}.png"), picture(i))
    summary, _ = run(tmp_path, folder, image_fps=10.0)
    assert summary.frames == 6 and summary.found == 5


def test_max_frames_stops_early_with_both_files_complete(tmp_path):
    summary, _ = run(tmp_path, write_mp4(tmp_path / "clip.mp4", 10), max_frames=3)
    assert summary.frames == 3
    assert len(read_bag(summary.bag_path)[IMAGE_TOPIC]) == 3
    assert len(summary.csv_path.read_text().splitlines()) == 4


def test_outputs_that_exist_are_not_overwritten(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", 2)
    run(tmp_path, video)
    with pytest.raises(CamservoError, match=r"poses\.csv: already exists"):
        run(tmp_path, video)


def test_bad_footage_is_refused_before_the_models_load(tmp_path):
    with pytest.raises(CamservoError, match="no such file or folder"):
        track(DeploymentPaths(tmp_path), str(tmp_path / "x.mp4"), tmp_path / "o")
    assert not Path(tmp_path / "o.csv").exists()

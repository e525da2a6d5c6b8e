"""The detector's own pictures: a folder with YOLO labels, a video with a few boxes drawn."""

import json

import cv2
import numpy as np
import pytest

from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import build_dataset, used_pictures
from camservo.detect.sources import (
    MAX_GAP_FRAMES,
    LabelledImage,
    folder_images,
    interpolated_boxes,
    load_video_boxes,
    robot_size_px,
    video_images,
)
from camservo.errors import CamservoError
from camservo.types import Box


def _picture(path, wh=(200, 100), box=None):
    image = np.full((wh[1], wh[0], 3), 90, np.uint8)
    if box is not None:
        cv2.rectangle(image, box[:2], box[2:], (20, 200, 240), -1)
    cv2.imwrite(str(path), image)


def test_a_folder_reads_labels_beside_or_under_labels_and_keeps_the_robot_classes(tmp_path):
    (tmp_path / "images").mkdir()
    (tmp_path / "labels").mkdir()
    _picture(tmp_path / "images/a.jpg")
    (tmp_path / "labels/a.txt").write_text("1 0.5 0.5 0.2 0.4\n0 0.1 0.1 0.05 0.05\n")
    _picture(tmp_path / "b.png")
    (tmp_path / "b.txt").write_text("1 0.25 0.5 0.1 0.2\n")
    _picture(tmp_path / "images/c.jpg")  # no label file: no robot in it
    images = {im.name: im for im in folder_images(str(tmp_path), classes=[1])}
    assert set(images) == {"a", "b", "c"}
    (a,) = images["a"].boxes
    assert a.xyxy_px == pytest.approx((80, 30, 120, 70))
    (other,) = images["a"].others  # class 0 is labelled, and not the robot
    assert other.xyxy_px == pytest.approx((15, 7.5, 25, 12.5))
    assert images["b"].boxes[0].xyxy_px == pytest.approx((40, 40, 60, 60))
    assert images["c"].boxes == () and all(im.drawn for im in images.values())
    assert len({im.group for im in images.values()}) == 3
    every_class = {im.name: im for im in folder_images(str(tmp_path))}
    assert len(every_class["a"].boxes) == 2 and every_class["a"].others == ()


def test_a_folder_glob_picks_only_what_matches(tmp_path):
    for name in ("x1", "x2", "y1"):
        _picture(tmp_path / f"{name}.jpg")
        (tmp_path / f"{name}.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    assert [im.name for im in folder_images(str(tmp_path / "x*.jpg"))] == ["x1", "x2"]


@pytest.mark.parametrize(
    ("label", "message"),
    [
        ("0 0.5 0.5 0.2\n", "line 1: want 'class cx cy w h'"),
        ("0 0.5 nan 0.2 0.2\n", "in \\[0, 1\\]"),
    ],
)
def test_a_bad_label_line_is_refused_in_one_line(tmp_path, label, message):
    _picture(tmp_path / "a.jpg")
    (tmp_path / "a.txt").write_text(label)
    with pytest.raises(CamservoError, match=message) as err:
        folder_images(str(tmp_path))
    assert "\n" not in str(err.value)


def test_a_folder_without_a_robot_box_is_refused(tmp_path):
    _picture(tmp_path / "a.jpg")
    (tmp_path / "a.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    with pytest.raises(CamservoError, match="no label file with a box of class \\[3\\]"):
        folder_images(str(tmp_path), classes=[3])
    with pytest.raises(CamservoError, match="no such folder"):
        folder_images(str(tmp_path / "missing"))


def _video(path, n, wh=(160, 120)):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, wh)
    for i in range(n):
        image = np.full((wh[1], wh[0], 3), 60, np.uint8)
        cv2.rectangle(image, (10 + i, 40), (40 + i, 70), (0, 220, 255), -1)
        writer.write(image)
    writer.release()


def _boxes_file(path, frames, wh=(160, 120)):
    path.write_text(
        json.dumps(
            {
                "schema": "camservo.video_boxes",
                "version": 1,
                "image_wh": list(wh),
                "frames": [{"frame": f, "box_xyxy_px": b} for f, b in frames],
            }
        )
    )
    return path


def test_a_video_is_interpolated_between_its_drawn_frames(tmp_path):
    _video(tmp_path / "v.avi", 12)
    boxes = _boxes_file(
        tmp_path / "b.json", [(0, [10, 40, 40, 70]), (10, [20, 40, 50, 70]), (11, [21, 40, 51, 70])]
    )
    images = video_images(tmp_path / "v.avi", boxes)
    by_name = {im.name: im for im in images}
    assert len(images) == 12 and by_name["f000005"].boxes[0].xyxy_px == pytest.approx(
        (15, 40, 45, 70)
    )
    assert [im.name for im in images if im.drawn] == ["f000000", "f000010", "f000011"]
    assert by_name["f000005"].group == 0 and by_name["f000011"].group == 1
    assert by_name["f000003"].load().shape == (120, 160, 3)


def test_far_apart_drawn_frames_are_not_interpolated(tmp_path):
    drawn = load_video_boxes(
        _boxes_file(tmp_path / "b.json", [(0, [1, 1, 9, 9]), (MAX_GAP_FRAMES + 1, [1, 1, 9, 9])])
    )
    assert sorted(interpolated_boxes(drawn)) == [0, MAX_GAP_FRAMES + 1]


def test_video_boxes_that_do_not_fit_the_video_are_refused_in_one_line(tmp_path):
    _video(tmp_path / "v.avi", 5)
    wrong_size = _boxes_file(
        tmp_path / "w.json", [(0, [1, 1, 9, 9]), (2, [1, 1, 9, 9])], (320, 240)
    )
    with pytest.raises(CamservoError, match="was drawn on 320x240"):
        video_images(tmp_path / "v.avi", wrong_size)
    too_late = _boxes_file(tmp_path / "l.json", [(0, [1, 1, 9, 9]), (40, [1, 1, 9, 9])])
    with pytest.raises(CamservoError, match="ends before drawn frame 40"):
        video_images(tmp_path / "v.avi", too_late)
    bad = _boxes_file(tmp_path / "n.json", [(3, [1, 1, 9, 9]), (2, [1, 1, 9, 9])])
    with pytest.raises(CamservoError, match="in order"):
        load_video_boxes(bad)


def _images(n, box, wh=(640, 480), drawn_every=0):
    image = np.zeros((wh[1], wh[0], 3), np.uint8)
    return [
        LabelledImage(
            f"f{i:03d}",
            i // 10,
            (box,),
            bool(drawn_every) and i % drawn_every == 0,
            lambda: image,
        )
        for i in range(n)
    ]


def test_the_stride_never_drops_a_drawn_frame(tmp_path):
    images = _images(30, Box(100, 100, 140, 140), drawn_every=7)  # 0, 7, 14, 21, 28
    cfg = DetectorTrainConfig(frame_stride=5, min_epoch_crops=1, background_crops=0)
    build_dataset(images, cfg, tmp_path / "ds", ([0, 1], [2]))
    names = {p.stem.split("_")[0] for p in (tmp_path / "ds/images").rglob("*.jpg")}
    assert {"f000", "f007", "f014", "f021", "f028"} <= names
    assert {"f005", "f010", "f015"} <= names and "f001" not in names


def test_a_faster_camera_gives_no_more_frames_of_a_spin_and_they_span_it():
    # Two spins filmed at a high frame rate (200 frames each, drawn at both ends) and a
    # short one under the limit.
    images = [
        LabelledImage(f"f{i:03d}", group, (Box(0, 0, 9, 9),), i in (0, n - 1), lambda: None)
        for group, n in ((0, 200), (1, 200), (2, 30))
        for i in range(n)
    ]
    cfg = DetectorTrainConfig(frame_stride=2, max_frames_per_spin=20)
    used = used_pictures(images, cfg)
    for group, n in ((0, 200), (1, 200)):
        ours = [int(im.name[1:]) for im in used if im.group == group]
        interpolated = [i for i in ours if i not in (0, n - 1)]
        assert len(interpolated) == 20 and {0, n - 1} <= set(ours)
        gaps = np.diff(interpolated)
        assert gaps.max() <= 1.5 * gaps.min()  # spread evenly, not the first twenty
        assert interpolated[0] <= 2 and interpolated[-1] >= n - 3
    assert sum(im.group == 2 for im in used) == 16  # 15 strided and the drawn last one
    everything = used_pictures(images, cfg.model_copy(update={"max_frames_per_spin": 0}))
    assert len(everything) > len(used) and set(map(id, used)) <= set(map(id, everything))


def test_crops_and_window_follow_the_robot_size(tmp_path):
    cfg = DetectorTrainConfig(min_epoch_crops=1)
    small = build_dataset(_images(20, Box(100, 100, 140, 179)), cfg, tmp_path / "a", ([0], [1]))
    assert (small.crop_px, small.window_px) == (160, 224)  # the built-in robot's sizes
    big = _images(20, Box(300, 300, 500, 480), wh=(1920, 1080))
    large = build_dataset(big, cfg, tmp_path / "b", ([0], [1]))
    assert large.crop_px >= 400 and large.window_px >= 560
    assert robot_size_px(big) == (200.0, 200.0)


def test_a_frame_larger_than_the_search_also_gives_crops_at_the_search_scale(tmp_path):
    cfg = DetectorTrainConfig(
        min_epoch_crops=1, background_crops=0, search_max_px=640, frame_stride=1
    )
    images = _images(20, Box(900, 500, 1000, 600), wh=(1920, 1080))
    summary = build_dataset(images, cfg, tmp_path / "ds", ([0], [1]))
    shrunk = list((tmp_path / "ds/images/train").glob("*s_*.jpg"))
    assert len(shrunk) == 10 and summary.train_images == 20
    (line,) = (tmp_path / "ds/labels/train" / f"{shrunk[0].stem}.txt").read_text().splitlines()
    w_norm = float(line.split()[3])
    assert w_norm * summary.crop_px == pytest.approx(100 / 3, abs=1)  # the robot a third as big


def test_few_pictures_get_enough_crops_for_an_epoch(tmp_path):
    cfg = DetectorTrainConfig(min_epoch_crops=64, background_crops=0, frame_stride=1)
    summary = build_dataset(_images(20, Box(100, 100, 140, 140)), cfg, tmp_path / "ds", ([0], [1]))
    assert summary.train_images == 70  # 7 crops of each of the 10 training pictures


def test_few_pictures_get_background_crops_in_the_same_share_as_robot_crops(tmp_path):
    # Ten pictures make 26 robot crops each: one background crop a picture would leave
    # the parts of the picture far from the robots all but unseen.
    cfg = DetectorTrainConfig(min_epoch_crops=256, background_crops=0.25, frame_stride=1)
    build_dataset(_images(20, Box(100, 100, 140, 140)), cfg, tmp_path / "ds", ([0], [1]))
    labels = list((tmp_path / "ds/labels/train").glob("*.txt"))
    empty = [p for p in labels if not p.read_text().strip()]
    assert len(labels) - len(empty) == 260
    assert 0.15 < len(empty) / 260 < 0.35


def test_things_labelled_as_not_the_robot_get_crops_of_their_own(tmp_path):
    # A white square where a person, say, was labelled: by chance a crop without the robot
    # shows it about once in a hundred; half of them must.
    image = np.zeros((480, 640, 3), np.uint8)
    image[400:420, 500:520] = 255
    robot, person = Box(100, 100, 140, 140), Box(500, 400, 520, 420)
    images = [
        LabelledImage(f"f{i}", i, (robot,), True, lambda: image, (person,)) for i in range(10)
    ]
    cfg = DetectorTrainConfig(crop_px=64, min_epoch_crops=200, background_crops=0.5)
    build_dataset(images, cfg, tmp_path / "ds", (list(range(9)), [9]))
    empty = [p for p in (tmp_path / "ds/labels/train").glob("*.txt") if not p.read_text().strip()]
    crops = [cv2.imread(str(tmp_path / f"ds/images/train/{p.stem}.jpg")) for p in empty]
    showing = sum(int((c > 200).all(axis=2).sum() > 300) for c in crops)
    assert len(empty) > 60
    assert 0.3 < showing / len(empty) < 0.7

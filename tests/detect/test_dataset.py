import numpy as np
import pytest

from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import (
    build_dataset,
    crop_labels,
    robot_crop_origin,
    shuffled_split,
    split_groups,
    yolo_label,
)
from camservo.detect.sources import spin_images
from camservo.errors import CamservoError
from camservo.io.recording import Recording
from camservo.spin.schema import LabelledFrame, SpinLabels
from camservo.types import Box


@pytest.mark.parametrize(
    ("n", "val", "expected"),
    [(5, 1, ([0, 1, 2, 3], [4])), (3, 2, ([0], [1, 2]))],
)
def test_split_by_spin(n, val, expected):
    assert split_groups(list(range(n)), val) == expected


def test_split_needs_a_training_spin():
    with pytest.raises(CamservoError, match="none of the 2"):
        split_groups([0, 1], 2)


def test_a_folder_split_is_seeded_and_holds_one_out_at_least():
    train, val = shuffled_split(list(range(10)), 0.2, seed=3)
    assert len(val) == 2 and sorted(train + val) == list(range(10))
    assert shuffled_split(list(range(10)), 0.2, seed=3) == (train, val)
    assert len(shuffled_split([0, 1, 2], 0.01, seed=0)[1]) == 1


def test_yolo_label_is_normalised_to_the_crop():
    assert yolo_label(Box(110, 220, 130, 260), (100, 200), (80, 80)) == (
        "0 0.250000 0.500000 0.250000 0.500000"
    )


@pytest.mark.parametrize("seed", range(20))
def test_robot_crops_hold_the_whole_box_and_stay_in_the_image(seed):
    rng = np.random.default_rng(seed)
    u1, v1 = rng.uniform(0, 600), rng.uniform(0, 435)
    box = Box(u1, v1, u1 + 40, v1 + 45)
    u, v = robot_crop_origin(box, (640, 480), (160, 160), rng)
    assert 0 <= u <= 480 and 0 <= v <= 320
    assert u <= box.u1 and box.u2 <= u + 160 and v <= box.v1 and box.v2 <= v + 160


def test_crop_labels_keep_every_robot_mostly_inside_and_drop_slivers():
    inside, half_out, sliver = Box(10, 10, 30, 30), Box(70, 10, 90, 30), Box(78, 50, 100, 70)
    lines = crop_labels((inside, half_out, sliver), (0, 0), (80, 80)).splitlines()
    assert lines == [
        yolo_label(inside, (0, 0), (80, 80)),
        yolo_label(Box(70, 10, 80, 30), (0, 0), (80, 80)),
    ]


def test_dataset_keeps_validation_spins_out_of_training(spin_dataset_inputs, tmp_path):
    recording, labels = spin_dataset_inputs
    cfg = DetectorTrainConfig(
        crop_px=64, frame_stride=1, background_crops=0.5, val_spins=1, min_epoch_crops=1
    )
    with Recording(recording) as rec:
        summary = build_dataset(spin_images(rec, labels), cfg, tmp_path / "ds", ([0, 1], [2]))
    val_frames = {f.frame for f in labels.frames if f.spin == 2}
    train_names = list((tmp_path / "ds/images/train").glob("*.jpg"))
    assert summary.val_groups == [2] and summary.train_groups == [0, 1]
    assert not any(int(p.stem[1:7]) in val_frames for p in train_names)
    assert summary.train_images == len(train_names) > 0
    for label in (tmp_path / "ds/labels/train").glob("*.txt"):
        for line in label.read_text().splitlines():
            cls, *xywh = line.split()
            assert cls == "0" and all(0.0 <= float(x) <= 1.0 for x in xywh)
    assert "names" in (tmp_path / "ds/data.yaml").read_text()


@pytest.fixture
def spin_dataset_inputs(spin_recording):
    path, annotations, truth = spin_recording
    frames = []
    for k, spin in enumerate(annotations.spins):
        for i in range(spin.first_frame, spin.last_frame + 1):
            frames.append(LabelledFrame(frame=i, spin=k, box_xyxy_px=truth[i].xyxy_px))
    return path, SpinLabels(method="truth-for-test", image_wh=annotations.image_wh, frames=frames)

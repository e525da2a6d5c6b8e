import numpy as np
import pytest

from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import (
    background_crop_origin,
    build_dataset,
    robot_crop_origin,
    split_spins,
    yolo_label,
)
from camservo.errors import CamservoError
from camservo.spin.schema import LabelledFrame, SpinLabels
from camservo.types import Box


@pytest.mark.parametrize(
    ("n", "val", "expected"),
    [(5, 1, ([0, 1, 2, 3], [4])), (3, 2, ([0], [1, 2]))],
)
def test_split_by_spin(n, val, expected):
    assert split_spins(n, val) == expected


def test_split_needs_a_training_spin():
    with pytest.raises(CamservoError, match="none of the 2"):
        split_spins(2, 2)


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


def test_background_crops_miss_the_robot():
    rng = np.random.default_rng(1)
    box = Box(300, 200, 340, 260)
    for _ in range(20):
        u, v = background_crop_origin(box, (640, 480), (160, 160), rng)
        assert u + 160 <= box.u1 or u >= box.u2 or v + 160 <= box.v1 or v >= box.v2


def test_dataset_keeps_validation_spins_out_of_training(spin_dataset_inputs, tmp_path):
    recording, labels = spin_dataset_inputs
    cfg = DetectorTrainConfig(crop_px=64, frame_stride=1, background_crops=0.5, val_spins=1)
    summary = build_dataset(recording, labels, cfg, tmp_path / "ds")
    val_frames = {f.frame for f in labels.frames if f.spin == 2}
    train_names = list((tmp_path / "ds/images/train").glob("*.jpg"))
    assert summary.val_spins == [2] and summary.train_spins == [0, 1]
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

"""The detector step around the training itself: its length, its inputs, its failure.

Ultralytics is replaced by a stand-in that reports fixed metrics, so these run in
milliseconds; the real training is tests/detect/test_pipeline.py's.
"""

import json
import math
from pathlib import Path

import cv2
import pytest

from camservo.deployment import open_deployment
from camservo.detect import yolo
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.detector import Detection
from camservo.detect.hard_negatives import CROPS_PER_BOX
from camservo.detect.steps import DetectorInput, load_deployment_detector, train_detector
from camservo.errors import CamservoError
from camservo.types import Box


@pytest.mark.parametrize(
    ("images", "batch", "steps", "expected"),
    [(8, 16, 1000, 1000), (800, 16, 1000, 20), (33, 16, 10, 4)],
)
def test_training_length_is_counted_in_gradient_steps(images, batch, steps, expected):
    cfg = DetectorTrainConfig(steps=steps, batch=batch, patience_steps=300)
    epochs, patience = yolo.schedule(cfg, images)
    per_epoch = math.ceil(images / batch)
    assert epochs == expected
    assert patience == math.ceil(300 / per_epoch)


def _epochs_until_stopped(plateau: yolo.Map50Plateau, map50s: list[float]) -> int:
    trainer = type("Trainer", (), {"stop": False, "metrics": {}})()
    for epoch, map50 in enumerate(map50s, 1):
        trainer.metrics = {"metrics/mAP50(B)": map50}
        plateau(trainer)
        if trainer.stop:
            return epoch
    return len(map50s)


def test_training_stops_once_validation_map50_stops_rising():
    # A detector that found the robot at once (the base detector on spins) stops after
    # patience epochs; one still rising, even after a dip, trains on.
    assert _epochs_until_stopped(yolo.Map50Plateau(3, 0.005), [0.995] * 10) == 4
    rising = [0.42, 0.71, 0.93, 0.84, 0.97, 0.98, 0.985, 0.992, 0.977]
    assert _epochs_until_stopped(yolo.Map50Plateau(2, 0.005), rising) == len(rising)
    # a rise smaller than min_delta is no rise
    assert _epochs_until_stopped(yolo.Map50Plateau(2, 0.01), [0.9, 0.905, 0.909, 0.95]) == 3


def test_no_plateau_is_counted_before_validation_map50_reaches_the_floor():
    # From random weights mAP50 lies near 0 for epochs before it climbs.
    from_scratch = [0.0, 0.003, 0.002, 0.004, 0.001, 0.3, 0.7, 0.9, 0.95, 0.95, 0.95, 0.95]
    assert _epochs_until_stopped(yolo.Map50Plateau(2, 0.005, 0.5), from_scratch) == 11
    assert _epochs_until_stopped(yolo.Map50Plateau(2, 0.005), from_scratch) == 3
    # one that never reaches it trains to its steps (and the step then fails loudly)
    assert _epochs_until_stopped(yolo.Map50Plateau(2, 0.005, 0.5), [0.1] * 8) == 8


def test_an_epoch_count_still_wins_where_it_is_set():
    assert yolo.schedule(DetectorTrainConfig(epochs=7, patience=2), 800) == (7, 2)


class FakeTraining:
    """train_yolo, export_onnx and the mining detector without Ultralytics: fixed metrics,
    empty files, and the boxes `found` on every picture."""

    def __init__(
        self, monkeypatch, map50: float, found: tuple[Detection, ...] = (), epochs: int = 0
    ):
        """epochs: how many the first round runs before a plateau (0: all it may)."""
        self.calls: list[dict] = []
        self.exports: list[tuple[int, int]] = []
        monkeypatch.setattr(yolo, "train_yolo", self.train)
        monkeypatch.setattr(yolo, "export_onnx", self.export)
        monkeypatch.setattr(yolo, "YoloDetector", self.detector)
        self.map50, self.found, self.mined, self.epochs = map50, found, [], epochs

    def train(
        self,
        data_yaml,
        cfg,
        out_dir,
        imgsz,
        train_images,
        on_epoch=None,
        name="train",
        keep="best",
        lr=None,
    ):
        call = {"imgsz": imgsz, "train_images": train_images, "cfg": cfg, "name": name}
        self.calls.append(call | {"keep": keep, "lr": lr})
        kept = Path(out_dir) / name / "weights" / f"{keep}.pt"
        kept.parent.mkdir(parents=True, exist_ok=True)
        kept.write_bytes(name.encode())
        epochs = self.epochs or yolo.schedule(cfg, train_images)[0]  # Ultralytics' log
        rows = "".join(f"{e + 1}, {self.map50}\n" for e in range(epochs))
        (kept.parent.parent / "results.csv").write_text("epoch, metrics/mAP50(B)\n" + rows)
        return kept, {"metrics/mAP50(B)": self.map50, "metrics/recall(B)": self.map50}, 1.0

    def detector(self, weights, imgsz, conf, iou):
        fake = self

        class Found:
            def detect(self, frame):
                fake.mined.append((Path(weights).parent.parent.name, imgsz, conf))
                return list(fake.found)

        return Found()

    def export(self, weights, image_wh, out, **thresholds):
        self.exports.append(tuple(image_wh))
        Path(out).write_bytes(b"onnx")
        return Path(out)


def test_a_folder_of_pictures_trains_with_crops_sized_by_its_boxes(
    tmp_path, picture_folder, monkeypatch
):
    fake = FakeTraining(monkeypatch, map50=0.9)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=10, search_max_px=128)
    summary = train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    assert fake.calls[0]["imgsz"] == summary.crop_px == 128  # 2 x 50 px, up to a multiple of 32
    assert fake.exports == [(128, 96), (64, 48), (summary.window_px, summary.window_px)]
    metrics = json.loads((deploy.detector_dir / "metrics.json").read_text())
    assert metrics["largest_robot_px"] == pytest.approx(50, abs=0.1)  # the half pass' floor
    assert metrics["source"] == f"images {picture_folder}" and len(metrics["val_groups"]) == 1


def test_a_detector_that_learned_nothing_fails_the_step_in_one_line_and_keeps_its_files(
    tmp_path, picture_folder, monkeypatch
):
    FakeTraining(monkeypatch, map50=0.0)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    source = DetectorInput(images=str(picture_folder))
    with pytest.raises(CamservoError, match=r"learned too little: validation mAP50 0\.000") as err:
        train_detector(deploy, DetectorTrainConfig(min_epoch_crops=4), source=source)
    assert "\n" not in str(err.value) and "--steps" in str(err.value)
    assert (deploy.detector_dir / "metrics.json").is_file()
    assert (deploy.detector_dir / "detector.pt").is_file()


def test_a_video_needs_its_boxes(tmp_path, monkeypatch):
    FakeTraining(monkeypatch, map50=0.9)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    with pytest.raises(CamservoError, match="boxes drawn on it are missing"):
        train_detector(deploy, DetectorTrainConfig(), source=DetectorInput(video=tmp_path / "v"))


def test_the_base_detector_missing_from_an_install_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setattr(yolo, "BASE_WEIGHTS", tmp_path / "missing.pt")
    with pytest.raises(CamservoError, match=r"model: yolov8n\.yaml"):
        yolo._initial_model(DetectorTrainConfig(model="base"))


def test_the_window_comes_from_the_window_model_not_the_config(tmp_path, monkeypatch):
    class Sized:
        def __init__(self, px):
            self.meta = type("Meta", (), {"input_hw": (px, px)})()

    from camservo.detect import steps

    monkeypatch.setattr(steps, "OnnxDetector", Sized)
    monkeypatch.setattr(steps, "load_detector", lambda path, **kw: Sized(288))
    deploy = open_deployment(tmp_path / "deploy", create=True)
    deploy.detector_dir.mkdir(parents=True)
    for name in ("detector.onnx", "detector_window.onnx"):
        (deploy.detector_dir / name).write_bytes(b"")
    assert load_deployment_detector(deploy).window_px == 288


def test_a_deployment_with_a_half_scale_model_searches_whole_frames_at_both_scales(
    tmp_path, monkeypatch
):
    from camservo.detect import steps
    from camservo.detect.detector import TwoScaleDetector

    monkeypatch.setattr(steps, "load_detector", lambda path, **kw: path.name)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    deploy.detector_dir.mkdir(parents=True)
    (deploy.detector_dir / "detector.onnx").write_bytes(b"")
    assert steps.load_whole_frame_detector(deploy) == "detector.onnx"  # trained before it
    (deploy.detector_dir / "detector_half.onnx").write_bytes(b"")
    (deploy.detector_dir / "metrics.json").write_text('{"largest_robot_px": 84.0}')
    whole = steps.load_whole_frame_detector(deploy)
    assert isinstance(whole, TwoScaleDetector) and whole.min_half_px == 84.0
    assert (whole.full, whole.half) == ("detector.onnx", "detector_half.onnx")
    (deploy.detector_dir / "metrics.json").write_text('{"largest_robot_px": 8')
    with pytest.raises(CamservoError, match=r"detector metrics .*metrics\.json' cannot be read"):
        steps.load_whole_frame_detector(deploy)


def _spin_deployment(root, place, half):
    """A deployment with a labelled spin recording of one model: a box of half-width half
    turning at each of 3 places (labels: the true boxes)."""
    from camservo.config import write_json
    from camservo.spin.schema import LabelledFrame, SpinLabels
    from spinkit import ROBOT_BGR, record_spins

    def draw(image, spot, k):
        cu, cv = spot
        box = Box(cu - half, cv - 8, cu + half, cv + 8)
        image[int(box.v1) : int(box.v2), int(box.u1) : int(box.u2)] = ROBOT_BGR
        return box

    deploy = open_deployment(root, create=True)
    places = [(place[0] + 30 * k, place[1]) for k in range(3)]
    annotations, truth = record_spins(deploy.spin_recording, places, 6, draw, seed=0)
    frames = [
        LabelledFrame(frame=i, spin=k, box_xyxy_px=truth[i].xyxy_px)
        for k, s in enumerate(annotations.spins)
        for i in range(s.first_frame, s.last_frame + 1)
    ]
    labels = SpinLabels(method="linear", image_wh=annotations.image_wh, frames=frames)
    write_json(labels, deploy.spin_labels)
    return deploy


def test_each_robot_model_spun_in_its_own_deployment_is_a_class(tmp_path, monkeypatch):
    from camservo.detect.steps import MODEL_GROUPS

    FakeTraining(monkeypatch, map50=0.9)
    own = _spin_deployment(tmp_path / "wide", (40, 40), 12)
    _spin_deployment(tmp_path / "narrow", (40, 90), 5)
    cfg = DetectorTrainConfig(
        robot_model="wide", other_models={"narrow": "../narrow"}, min_epoch_crops=1, crop_px=64
    )
    train_detector(own, cfg)
    dataset = own.detector_dir / "dataset"
    widths = {"0": set(), "1": set()}
    for label in dataset.glob("labels/*/*.txt"):
        for line in label.read_text().splitlines():
            cls, _, _, w, _ = line.split()
            widths[cls].add(round(float(w) * 64))
    assert widths["0"] == {24} and widths["1"] == {10}  # each model's boxes, its own class
    assert "wide" in (dataset / "data.yaml").read_text()
    metrics = json.loads((own.detector_dir / "metrics.json").read_text())
    assert metrics["classes"] == ["wide", "narrow"]
    # the last spin of each model validates
    assert metrics["val_groups"] == [2, MODEL_GROUPS + 2]


def test_another_model_filmed_by_another_camera_is_refused(tmp_path, monkeypatch):
    FakeTraining(monkeypatch, map50=0.9)
    own = _spin_deployment(tmp_path / "a", (40, 40), 12)
    other = _spin_deployment(tmp_path / "b", (40, 90), 5)
    labels = json.loads(other.spin_labels.read_text())
    labels["image_wh"] = [640, 480]
    other.spin_labels.write_text(json.dumps(labels))
    cfg = DetectorTrainConfig(robot_model="a", other_models={"b": str(other.root)})
    with pytest.raises(CamservoError, match="one camera films every model"):
        train_detector(own, cfg)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"other_models": {"b": "x"}}, "robot_model: name this deployment's robot model"),
        ({"robot_model": "a", "other_models": {"a": "x"}}, "is this deployment's own model"),
        ({"robot_model": "a", "other_models": {"b c": "x"}}, "is not a model name"),
    ],
)
def test_robot_models_are_checked_where_they_are_set(fields, message):
    with pytest.raises(ValueError, match=message):
        DetectorTrainConfig(**fields)


def test_other_models_with_pictures_are_refused_before_any_picture_is_read(tmp_path):
    deploy = open_deployment(tmp_path / "d", create=True)
    cfg = DetectorTrainConfig(robot_model="a", other_models={"b": "x"})
    source = DetectorInput(images=str(tmp_path / "no-such-folder"))
    with pytest.raises(CamservoError, match="pictures or a video teach one robot"):
        train_detector(deploy, cfg, source=source)


def test_hard_negatives_join_the_training_for_its_last_steps(tmp_path, picture_folder, monkeypatch):
    # A box in the pictures' empty corner (the robot is at u 40 to 85) and one on the robot.
    fake = FakeTraining(
        monkeypatch,
        map50=0.9,
        found=(Detection(Box(120, 0, 160, 30), 0.3), Detection(Box(41, 41, 80, 90), 0.9)),
    )
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=40, steps=300, hard_negative_steps=100)
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    first, last = fake.calls
    assert (first["cfg"].steps, last["cfg"].steps) == (200, 100)
    assert last["cfg"].model == str(deploy.detector_dir / "train" / "weights" / "best.pt")
    assert last["name"] != first["name"] and last["cfg"].warmup_epochs == 0
    # Validation crops cannot see false boxes: the round ends on its last weights.
    assert (first["keep"], last["keep"]) == ("best", "last")
    assert (deploy.detector_dir / "detector.pt").read_bytes() == last["name"].encode()
    # The round-one weights mined the training pictures at the score asked for; both
    # weights then searched the held-out pictures whole at the deployment's.
    searched = {(m[0], m[2]) for m in fake.mined}
    assert searched == {("train", 0.05), ("train", 0.25), ("train_hard_negatives", 0.25)}
    hard = json.loads((deploy.detector_dir / "metrics.json").read_text())["hard_negatives"]
    train_pictures = hard["pictures"]
    assert train_pictures == 5 and hard["false_boxes"] == hard["boxes_used"] == train_pictures
    assert hard["crops"] == CROPS_PER_BOX * train_pictures
    assert last["train_images"] == first["train_images"] + hard["crops"]
    crops = sorted((deploy.detector_dir / "dataset" / "images" / "train").glob("*_hard*.jpg"))
    assert len(crops) == hard["crops"]
    for crop in crops:  # each holds the corner box, and is labelled with the robot it holds
        image = cv2.imread(str(crop))
        label = (crop.parent.parent.parent / "labels" / "train" / f"{crop.stem}.txt").read_text()
        assert image.shape[1] >= 40 and bool(label) == ((image[..., 2] > 200).sum() > 0)


def test_a_first_round_ended_early_on_a_plateau_gets_a_second_no_longer(
    tmp_path, picture_folder, monkeypatch
):
    found = (Detection(Box(120, 0, 160, 30), 0.3),)
    fake = FakeTraining(monkeypatch, map50=0.9, found=found, epochs=2)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=40, steps=300, hard_negative_steps=100, batch=8)
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    first, last = fake.calls
    per_epoch = math.ceil(first["train_images"] / 8)
    assert last["cfg"].steps == 2 * per_epoch < 100
    assert last["cfg"].map50_patience_steps == 0  # validation cannot see false boxes
    metrics = json.loads((deploy.detector_dir / "metrics.json").read_text())
    assert metrics["epochs"] == 2 + metrics["hard_negatives"]["epochs"]


def test_hard_negatives_are_at_most_half_the_training_crops(tmp_path, picture_folder, monkeypatch):
    many = tuple(Detection(Box(100 + i, 0, 150 + i, 30), 0.3 + i / 100) for i in range(10))
    fake = FakeTraining(monkeypatch, map50=0.9, found=many)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=10, steps=300, hard_negative_steps=100)
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    hard = json.loads((deploy.detector_dir / "metrics.json").read_text())["hard_negatives"]
    assert hard["false_boxes"] == 50 and 0 < hard["crops"] <= fake.calls[0]["train_images"] / 2
    assert hard["best_score"] == pytest.approx(0.39)


def test_no_round_of_hard_negatives_when_no_false_box_reaches_the_threshold(
    tmp_path, picture_folder, monkeypatch
):
    # Boxes the deployment would not act on (under conf) are nothing to train away.
    weak = (Detection(Box(120, 0, 160, 30), 0.2), Detection(Box(100, 0, 140, 20), 0.24))
    fake = FakeTraining(monkeypatch, map50=0.9, found=weak)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=10, steps=300, hard_negative_steps=100, conf=0.25)
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    assert len(fake.calls) == 1 and fake.mined
    hard = json.loads((deploy.detector_dir / "metrics.json").read_text())["hard_negatives"]
    assert hard["false_boxes"] == 10 and hard["best_score"] == pytest.approx(0.24)
    assert hard["crops"] == hard["epochs"] == 0
    assert not list((deploy.detector_dir / "dataset" / "images" / "train").glob("*_hard*"))
    assert (deploy.detector_dir / "detector.pt").read_bytes() == fake.calls[0]["name"].encode()


@pytest.mark.parametrize(
    "settings",
    [{"hard_negative_steps": 0}, {"steps": 200, "hard_negative_steps": 200}, {"epochs": 3}],
)
def test_no_round_of_hard_negatives_where_it_is_off(
    tmp_path, picture_folder, monkeypatch, settings
):
    fake = FakeTraining(monkeypatch, map50=0.9, found=(Detection(Box(120, 0, 160, 30), 0.2),))
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=10, **settings)
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    assert len(fake.calls) == 1 and fake.mined == []
    assert fake.calls[0]["cfg"].steps == cfg.steps
    assert json.loads((deploy.detector_dir / "metrics.json").read_text())["hard_negatives"] is None


def test_the_last_weights_carry_the_last_epochs_validation(tmp_path):
    results = tmp_path / "results.csv"
    results.write_text(
        "epoch,  train/box_loss,  metrics/mAP50(B),  metrics/recall(B)\n"
        "1, 1.9, 0.95, 0.90\n"
        "2, 1.5, 0.91, 0.97\n"
    )
    metrics = yolo._last_epoch_metrics(results, {"metrics/mAP50(B)": 0.99})
    assert metrics == {"metrics/mAP50(B)": 0.91, "metrics/recall(B)": 0.97}
    assert yolo._last_epoch_metrics(tmp_path / "missing.csv", {"a": 1.0}) == {"a": 1.0}


def _unlearning(monkeypatch, lost: set[str]) -> FakeTraining:
    """A training whose first round finds the robot and a false box, and whose weights
    trained in the Ultralytics folders named in lost find nothing in a whole picture."""
    robot, false = Detection(Box(42, 40, 82, 90), 0.9), Detection(Box(120, 0, 160, 30), 0.3)
    fake = FakeTraining(monkeypatch, map50=0.99)

    def detector(weights, imgsz, conf, iou):
        found = [] if Path(weights).parent.parent.name in lost else [robot, false]
        return type("Found", (), {"detect": lambda self, frame: found})()

    monkeypatch.setattr(yolo, "YoloDetector", detector)
    return fake


@pytest.mark.parametrize("gentle_lost", [True, False])
def test_a_hard_negative_round_that_unlearnt_the_robot_is_tried_again_gentler_or_dropped(
    tmp_path, picture_folder, monkeypatch, gentle_lost
):
    # The round's weights find nothing in a whole picture, whatever validation on crops
    # says: it is tried again from the first round's weights at the lower rate, and
    # where that too loses the robot the first round's weights stand, and the step says so.
    lost = {"train_hard_negatives"} | ({"train_hard_negatives_gentle"} if gentle_lost else set())
    fake = _unlearning(monkeypatch, lost)
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(min_epoch_crops=10, steps=300, hard_negative_steps=100)
    lines = []
    source = DetectorInput(images=str(picture_folder))
    train_detector(deploy, cfg, source=source, events=lines.append)
    names = ["train", "train_hard_negatives", "train_hard_negatives_gentle"]
    assert [c["name"] for c in fake.calls] == names
    assert [c["lr"] for c in fake.calls] == [None, None, cfg.hard_negative_retry_lr]
    assert fake.calls[2]["cfg"].model == fake.calls[1]["cfg"].model  # the first round's
    kept = (deploy.detector_dir / "detector.pt").read_bytes()
    hard = json.loads((deploy.detector_dir / "metrics.json").read_text())["hard_negatives"]
    if gentle_lost:
        assert kept == b"train" and hard["kept"] is False
        assert hard["whole_frame_recall50"] == [1.0, 0.0, 0.0]
        assert "hard-negative round's weights were dropped" in lines[-1].message
    else:
        assert kept == b"train_hard_negatives_gentle" and hard["kept"] is True
        assert hard["whole_frame_recall50"] == [1.0, 0.0, 1.0]
        assert "dropped" not in lines[-1].message


def test_without_a_retry_rate_an_unlearnt_round_is_dropped_at_once(
    tmp_path, picture_folder, monkeypatch
):
    fake = _unlearning(monkeypatch, {"train_hard_negatives"})
    deploy = open_deployment(tmp_path / "deploy", create=True)
    cfg = DetectorTrainConfig(
        min_epoch_crops=10, steps=300, hard_negative_steps=100, hard_negative_retry_lr=0
    )
    train_detector(deploy, cfg, source=DetectorInput(images=str(picture_folder)))
    assert [c["name"] for c in fake.calls] == ["train", "train_hard_negatives"]
    assert (deploy.detector_dir / "detector.pt").read_bytes() == b"train"

"""Ultralytics YOLO, kept offline: training, ONNX export and PyTorch inference.

Ultralytics reaches for the network in several places (fonts for plots, weights for AMP
checks, pip for missing packages, analytics). Before it is first imported, camservo sets
YOLO_OFFLINE, YOLO_AUTOINSTALL=False and quiet logging (each can be overridden from the
environment) and trains with plots off. Offline there are no COCO weights to fetch: it
starts from the base detector camservo ships (`model: base`, from
benchmarks/base_detector.py: the simulator's robots and rooms), EfficientNet-Lite0's
ImageNet features (`model: lite0`, camservo.detect.lite0), a weights file, or a model yaml
(random weights).
"""

from __future__ import annotations

import csv
import logging
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from camservo.detect import lite0
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.detector import Detection, Detector
from camservo.errors import CamservoError
from camservo.onnx import DetectorModelMeta, write_metadata
from camservo.types import Box, Frame

os.environ.setdefault("YOLO_OFFLINE", "True")
os.environ.setdefault("YOLO_AUTOINSTALL", "False")
os.environ.setdefault("YOLO_VERBOSE", "False")
# albumentations asks PyPI for a newer version on import unless told not to.
os.environ.setdefault("NO_ALBUMENTATIONS_UPDATE", "1")


def _yolo() -> Any:
    from ultralytics import YOLO

    logging.getLogger("ultralytics").setLevel(logging.WARNING)
    _provide_offline_font()
    lite0.register()
    return YOLO


def _provide_offline_font() -> None:
    """Ultralytics checks for Arial.ttf on every dataset check and fetches it if missing.

    Offline that fetch is all it would try; matplotlib ships DejaVu Sans, which serves
    Ultralytics' label plots just as well, so it is put where Ultralytics looks.
    """
    from matplotlib import get_data_path
    from ultralytics.utils import USER_CONFIG_DIR

    for name in ("Arial.ttf", "Arial.Unicode.ttf"):
        target = Path(USER_CONFIG_DIR) / name
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf", target)


def paper_augmentations() -> list[Any]:
    """The paper's augmentations (brightness, contrast, JPEG compression, blur)."""
    import albumentations as A  # noqa: N812 - the name its docs use

    return [
        A.RandomBrightnessContrast(brightness_limit=0.25, contrast_limit=0.25, p=0.5),
        A.ImageCompression(quality_range=(35, 95), p=0.4),
        A.OneOf([A.Blur(blur_limit=(3, 5)), A.MotionBlur(blur_limit=(3, 7))], p=0.3),
    ]


BASE_MODEL = "base"
BASE_WEIGHTS = Path(__file__).parent / "assets" / "base_detector.pt"


def _initial_model(cfg: DetectorTrainConfig) -> tuple[Any, bool]:
    """The model to train, and whether it starts from pretrained weights."""
    if cfg.model == BASE_MODEL:
        if not BASE_WEIGHTS.is_file():
            raise CamservoError(
                f"the base detector {str(BASE_WEIGHTS)!r} is not in this install; set "
                "detector.model: yolov8n.yaml to train from random weights"
            )
        return _yolo()(str(BASE_WEIGHTS)), True
    if cfg.model == lite0.LITE0_MODEL:  # the backbone's ImageNet weights come with it
        return _yolo()(str(lite0.LITE0_YAML)), False
    if cfg.model.endswith(".pt"):
        if not Path(cfg.model).is_file():
            raise CamservoError(f"detector weights {cfg.model!r} do not exist")
        return _yolo()(cfg.model), True
    if not cfg.model.endswith(".yaml"):
        raise CamservoError(
            f"detector model {cfg.model!r} must be 'base', 'lite0', a .yaml or a .pt file"
        )
    return _yolo()(cfg.model), False


def steps_per_epoch(cfg: DetectorTrainConfig, train_images: int) -> int:
    """Gradient steps in an epoch of train_images pictures in cfg's batches."""
    return max(1, math.ceil(train_images / cfg.batch))


def schedule(cfg: DetectorTrainConfig, train_images: int) -> tuple[int, int]:
    """(epochs, patience in epochs) for cfg's gradient steps on train_images pictures."""
    per_epoch = steps_per_epoch(cfg, train_images)
    epochs = cfg.epochs or max(1, math.ceil(cfg.steps / per_epoch))
    patience = cfg.patience or max(1, math.ceil(cfg.patience_steps / per_epoch))
    return epochs, patience


def train_yolo(
    data_yaml: Path,
    cfg: DetectorTrainConfig,
    out_dir: Path,
    imgsz: int,
    train_images: int,
    on_epoch: Callable[[int, int, dict[str, float]], None] | None = None,
    name: str = "train",
    keep: Literal["best", "last"] = "best",
    lr: float | None = None,
) -> tuple[Path, dict[str, float], float]:
    """Train to a validation plateau or cfg's steps, in out_dir/name, with AdamW at lr
    (None: Ultralytics' automatic optimiser); the weights kept ("best" on validation, or
    the "last"), their validation metrics and the seconds taken."""
    # Ultralytics puts a relative project under its own runs/ folder: make it absolute.
    out_dir = Path(out_dir).resolve()
    model, pretrained = _initial_model(cfg)
    if on_epoch is not None:

        def report(trainer: Any) -> None:
            metrics = {k: float(v) for k, v in (trainer.metrics or {}).items()}
            on_epoch(trainer.epoch + 1, trainer.epochs, metrics)

        model.add_callback("on_fit_epoch_end", report)
    epochs, patience = schedule(cfg, train_images)
    if cfg.map50_patience_steps:
        per_epoch = steps_per_epoch(cfg, train_images)
        wait = max(1, math.ceil(cfg.map50_patience_steps / per_epoch))
        plateau = Map50Plateau(wait, cfg.map50_min_delta, cfg.min_val_map50)
        model.add_callback("on_fit_epoch_end", plateau)
    # momentum is AdamW's beta1: 0.9, as in Ultralytics' automatic choice
    optimiser = {} if lr is None else {"optimizer": "AdamW", "lr0": lr, "momentum": 0.9}
    t0 = time.monotonic()
    model.train(
        **optimiser,
        data=str(data_yaml),
        epochs=epochs,
        warmup_epochs=min(cfg.warmup_epochs, epochs / 4),
        imgsz=imgsz,
        batch=cfg.batch,
        patience=patience,
        seed=cfg.seed,
        device="cpu",
        workers=min(2, os.cpu_count() or 1),
        project=str(out_dir),
        name=name,
        exist_ok=True,
        pretrained=pretrained,
        plots=False,
        amp=False,
        verbose=False,
        augmentations=paper_augmentations(),
        hsv_h=0.0,
        hsv_v=0.3,
        close_mosaic=max(1, epochs // 5),
    )
    elapsed_s = time.monotonic() - t0
    kept = out_dir / name / "weights" / f"{keep}.pt"
    if not kept.is_file():
        raise CamservoError(f"training wrote no weights under {str(out_dir)!r}")
    metrics = {k: float(v) for k, v in model.trainer.metrics.items()}  # the best's
    if keep == "last":
        metrics = _last_epoch_metrics(out_dir / name / "results.csv", metrics)
    return kept, metrics, elapsed_s


class Map50Plateau:
    """Stops Ultralytics' training once validation mAP50 has reached floor and not risen
    by min_delta for patience epochs (its own patience watches fitness, mostly mAP50-95).

    Below floor the detector has not yet found the robot: from random weights mAP50 stays
    near 0 for epochs before it climbs, and a plateau there would stop a run that has
    only begun (ten real pictures: 0.003 after 3 epochs)."""

    def __init__(self, patience: int, min_delta: float, floor: float = 0.0):
        self.patience, self.min_delta, self.floor = patience, min_delta, floor
        self.best, self.since = -1.0, 0

    def __call__(self, trainer: Any) -> None:
        map50 = float((trainer.metrics or {}).get("metrics/mAP50(B)", 0.0))
        if map50 < self.floor or map50 >= self.best + self.min_delta:
            self.best, self.since = max(self.best, map50), 0
            return
        self.since += 1
        if self.since >= self.patience:
            trainer.stop = True


def _logged_epochs(results_csv: Path) -> list[dict[str, str]]:
    try:
        with results_csv.open(newline="") as f:
            return list(csv.DictReader(f))
    except OSError:
        return []


def epochs_run(weights: Path) -> int:
    """How many epochs the Ultralytics run that wrote weights (run/weights/x.pt) logged."""
    return len(_logged_epochs(Path(weights).parent.parent / "results.csv"))


def _last_epoch_metrics(results_csv: Path, fallback: dict[str, float]) -> dict[str, float]:
    """The validation metrics of the last epoch Ultralytics logged."""
    rows = _logged_epochs(results_csv)
    if not rows:
        return fallback
    return {k.strip(): float(v) for k, v in rows[-1].items() if k.strip().startswith("metrics/")}


def export_onnx(
    weights: Path,
    image_wh: tuple[int, int],
    out: Path,
    score_threshold: float = 0.25,
    iou_threshold: float = 0.5,
) -> Path:
    """Export for whole frames of image_wh (rounded up to the network's stride of 32).

    The file carries camservo's metadata (DetectorModelMeta): what the input is, how to
    read the output, the class names and the thresholds to use by default.
    """
    w, h = (-(-x // 32) * 32 for x in image_wh)
    # Ultralytics writes beside the weights under their stem's name: export from a copy in
    # a folder of its own, so that one export never overwrites another's file. Not
    # simplified (onnxslim): that took 2.3 of an export's 3.1 s, and ONNX Runtime's own
    # graph optimisation gives the same output to the bit at the same speed (53 and 52 ms
    # at 640x480 on the 2-core build machine).
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        copy = Path(shutil.copy(weights, Path(tmp) / "weights.pt"))
        model = _yolo()(str(copy))
        exported = Path(
            model.export(
                format="onnx", imgsz=(h, w), dynamic=False, simplify=False, opset=17, device="cpu"
            )
        )
        names = model.names
        meta = DetectorModelMeta(
            input_hw=(h, w),
            class_names=tuple(str(names[i]) for i in sorted(names)),
            score_threshold=score_threshold,
            iou_threshold=iou_threshold,
        )
        write_metadata(exported, meta)
        exported.replace(out)
    return out


class YoloDetector(Detector):
    """The PyTorch path: Ultralytics' own predict on whole frames."""

    def __init__(self, weights: Path, imgsz: int = 640, conf: float = 0.25, iou: float = 0.5):
        if not Path(weights).is_file():
            raise CamservoError(f"detector weights {str(weights)!r} do not exist")
        self.model = _yolo()(str(weights))
        self.imgsz, self.conf, self.iou = imgsz, conf, iou

    def detect(self, frame: Frame) -> list[Detection]:
        result = self.model.predict(
            frame.image_bgr,
            imgsz=self.imgsz,
            conf=self.conf,
            iou=self.iou,
            device="cpu",
            verbose=False,
        )[0]
        xyxy = result.boxes.xyxy.cpu().numpy()
        scores = result.boxes.conf.cpu().numpy()
        classes = result.boxes.cls.cpu().numpy()
        return [
            Detection(Box.from_xyxy(b), float(s), int(c))
            for b, s, c in zip(xyxy, scores, classes, strict=True)
            if b[2] > b[0] and b[3] > b[1]
        ]

    @property
    def class_names(self) -> tuple[str, ...]:
        names = self.model.names
        return tuple(str(names[i]) for i in sorted(names))

"""`camservo train detector`: dataset, training, ONNX export and metrics, in the deployment."""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from camservo.config import load_json, write_config
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import build_dataset
from camservo.detect.detector import Detector, OnnxDetector
from camservo.detect.window import WindowedDetector
from camservo.errors import CamservoError
from camservo.events import EventSink, Progress, Result, ignore
from camservo.paths import DeploymentPaths as Deployment
from camservo.spin.schema import SpinLabels

WEIGHTS_FILE = "detector.pt"
ONNX_FILE = "detector.onnx"
WINDOW_ONNX_FILE = "detector_window.onnx"
METRICS_FILE = "metrics.json"
STEP = "train_detector"


@dataclass(frozen=True)
class TrainSummary:
    weights: Path
    onnx: Path
    train_images: int
    val_images: int
    map50: float
    map50_95: float
    precision: float
    recall: float
    train_s: float
    total_s: float


def train_detector(
    deploy: Deployment, cfg: DetectorTrainConfig, events: EventSink = ignore
) -> TrainSummary:
    from camservo.detect.yolo import export_onnx, train_yolo  # imports torch: only when training

    t0 = time.monotonic()
    labels = load_json(
        deploy.require(deploy.spin_labels, "camservo label spins"), SpinLabels, "labels"
    )
    out = deploy.detector_dir
    out.mkdir(parents=True, exist_ok=True)
    data = build_dataset(deploy.spin_recording, labels, cfg, out / "dataset")
    events(Progress(STEP, "epochs", 0, cfg.epochs))

    def on_epoch(epoch: int, epochs: int, metrics: dict[str, float]) -> None:
        map50 = metrics.get("metrics/mAP50(B)", 0.0)
        events(Progress(STEP, f"epochs (val mAP50 {map50:.3f})", epoch, epochs))

    if (out / "train").exists():
        shutil.rmtree(out / "train")
    best, metrics, train_s = train_yolo(data.data_yaml, cfg, out, on_epoch)
    weights = out / WEIGHTS_FILE
    shutil.copyfile(best, weights)
    thresholds = {"score_threshold": cfg.conf, "iou_threshold": cfg.iou}
    onnx = export_onnx(weights, tuple(labels.image_wh), out / ONNX_FILE, **thresholds)
    export_onnx(weights, (cfg.window_px, cfg.window_px), out / WINDOW_ONNX_FILE, **thresholds)
    summary = TrainSummary(
        weights=weights,
        onnx=onnx,
        train_images=data.train_images,
        val_images=data.val_images,
        map50=metrics.get("metrics/mAP50(B)", 0.0),
        map50_95=metrics.get("metrics/mAP50-95(B)", 0.0),
        precision=metrics.get("metrics/precision(B)", 0.0),
        recall=metrics.get("metrics/recall(B)", 0.0),
        train_s=train_s,
        total_s=time.monotonic() - t0,
    )
    record = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(summary).items()}
    record |= {
        "train_spins": data.train_spins,
        "val_spins": data.val_spins,
        "labels_method": labels.method,
    }
    (out / METRICS_FILE).write_text(json.dumps(record, indent=1) + "\n")
    write_config(cfg, out / "detector_config.yaml")
    events(
        Result(
            STEP,
            record,
            f"detector: val mAP50 {summary.map50:.3f}, recall {summary.recall:.3f} on "
            f"{summary.val_images} held-out crops; trained in {summary.train_s:.0f} s; "
            f"{summary.weights}, {summary.onnx}",
        )
    )
    return summary


def export_window_model(deploy: Deployment) -> Path:
    """The window model for a deployment trained before there was one."""
    from camservo.detect.yolo import export_onnx

    cfg = deploy.section("detector", DetectorTrainConfig)
    weights = deploy.require(deploy.detector_dir / WEIGHTS_FILE, "camservo train detector")
    return export_onnx(
        weights,
        (cfg.window_px,) * 2,
        deploy.detector_dir / WINDOW_ONNX_FILE,
        score_threshold=cfg.conf,
        iou_threshold=cfg.iou,
    )


def load_detector(
    path: Path, imgsz: int = 640, conf: float | None = None, iou: float | None = None
) -> Detector:
    """ONNX Runtime for .onnx files, Ultralytics (PyTorch) for .pt files.

    conf and iou None: the thresholds an ONNX file was exported with (its metadata), 0.25
    and 0.5 for weights.
    """
    path = Path(path)
    if path.suffix == ".onnx":
        return OnnxDetector(path, conf, iou)
    if path.suffix == ".pt":
        from camservo.detect.yolo import YoloDetector

        return YoloDetector(
            path, imgsz, 0.25 if conf is None else conf, 0.5 if iou is None else iou
        )
    raise CamservoError(f"detector model {str(path)!r} must be a .onnx or .pt file")


def load_deployment_detector(deploy: Deployment) -> Detector:
    """The trained ONNX detector, searching near the last box when the window model exists."""
    cfg = deploy.section("detector", DetectorTrainConfig)
    whole = load_detector(
        deploy.require(deploy.detector_dir / ONNX_FILE, "camservo train detector"),
        conf=cfg.conf,
        iou=cfg.iou,
    )
    window_path = deploy.detector_dir / WINDOW_ONNX_FILE
    if not window_path.is_file():
        return whole
    return WindowedDetector(
        whole,
        load_detector(window_path, conf=cfg.conf, iou=cfg.iou),
        cfg.window_px,
        cfg.window_sure_score,
    )

"""A detector from a folder of real pictures: train on a few, score on the rest.

The pictures are `benchmarks/data/robocup_msl` (RoboCup MSL robots, Apache-2.0; its
README says where from): `camservo train detector --images` on `train/` (10 labelled
pictures, class 1 the robot), then the exported whole-frame model on every picture of
`test/`. A detection matches a robot's box at IoU 0.5 or more, greedily by score; recall
is matched robots over robots, precision matched detections over detections, the centre
error the median distance between matched box centres. whole_frame_ms_1080p times the
same weights exported for a 1920x1080 camera (searched at search_max_px) on a test
picture scaled to 1920x1080: resize, network and boxes, the median of 30 runs after 3.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np

from camservo.deployment import open_deployment
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.detector import OnnxDetector
from camservo.detect.sources import folder_images
from camservo.detect.steps import DetectorInput, train_detector
from camservo.detect.yolo import export_onnx
from camservo.errors import CamservoError
from camservo.types import Frame

DATA = Path(__file__).resolve().parents[1] / "data" / "robocup_msl"
DATASET = "RoboCup MSL robots from a robot's camera (github.com/andrepool/robocup_ml 20190606/r4)"
LICENCE = "Apache-2.0 (Copyright 2019-2024 Andre Pool)"
ROBOT_CLASS = 1
IOU = 0.5


def score(detector: OnnxDetector, test_dir: Path) -> dict[str, float | int]:
    robots = found = detections = 0
    centre_err: list[float] = []
    for n, im in enumerate(folder_images(str(test_dir), [ROBOT_CLASS])):
        dets = detector.detect(Frame(image_bgr=im.load(), t_s=float(n), index=n))
        detections += len(dets)
        robots += len(im.boxes)
        free = list(im.boxes)
        for d in sorted(dets, key=lambda d: -d.score):
            best = max(free, key=lambda b: b.iou(d.box), default=None)
            if best is not None and best.iou(d.box) >= IOU:
                free.remove(best)
                found += 1
                (du, dv), (bu, bv) = d.box.centre_px, best.centre_px
                centre_err.append(float(np.hypot(du - bu, dv - bv)))
    return {
        "test_images": n + 1,
        "test_robots": robots,
        "recall50": round(found / max(1, robots), 4),
        "precision50": round(found / max(1, detections), 4),
        "centre_err_px": round(float(np.median(centre_err)), 2) if centre_err else None,
    }


def whole_frame_ms_1080p(
    weights: Path, cfg: DetectorTrainConfig, picture: Path, work: Path
) -> float:
    s = min(1.0, cfg.search_max_px / 1920)
    model = export_onnx(weights, (round(1920 * s), round(1080 * s)), work / "detector_1080p.onnx")
    detector = OnnxDetector(model, conf=cfg.conf, iou=cfg.iou)
    frame = Frame(image_bgr=cv2.resize(cv2.imread(str(picture)), (1920, 1080)), t_s=0.0, index=0)
    times = []
    for k in range(33):
        t0 = time.perf_counter()
        detector.detect(frame)
        if k >= 3:
            times.append(time.perf_counter() - t0)
    return round(1000 * float(np.median(times)), 1)


def trained(work: Path, settings: dict) -> tuple[dict[str, object], Path, DetectorTrainConfig]:
    """Train on DATA/train in a fresh deployment under work; its scores on DATA/test."""
    deploy = open_deployment(work, create=True)
    cfg = DetectorTrainConfig.model_validate(settings)
    source = DetectorInput(images=str(DATA / "train"), classes=(ROBOT_CLASS,))
    try:
        summary = train_detector(deploy, cfg, source=source)
    except CamservoError as failed:  # learned too little: score what it learned anyway
        summary = None
        failure = str(failed)
    onnx = deploy.detector_dir / "detector.onnx"
    metrics = json.loads((deploy.detector_dir / "metrics.json").read_text())
    return (
        {
            "model": cfg.model,
            **score(OnnxDetector(onnx), DATA / "test"),
            "val_map50": round(metrics["map50"], 4),
            "train_s": round(metrics["train_s"], 1),
            "epochs": metrics["epochs"],
            "crop_px": metrics["crop_px"],
            "window_px": metrics["window_px"],
            "step_failed": None if summary is not None else failure,
        },
        deploy.detector_dir / "detector.pt",
        cfg,
    )


def measure(work: Path, settings: dict, compare: dict | None) -> dict[str, object]:
    """The detector from settings on the real pictures; compare (other settings, say
    from random weights) trained and scored the same way beside it."""
    work.mkdir(parents=True, exist_ok=True)
    result, weights, cfg = trained(work / "deployment", settings)
    picture = sorted((DATA / "test").glob("*.jpg"))[0]
    out = {
        "dataset": DATASET,
        "licence": LICENCE,
        "train_images": len(list((DATA / "train").glob("*.jpg"))),
        **result,
        "whole_frame_ms_1080p": whole_frame_ms_1080p(weights, cfg, picture, work),
        "settings": settings,
    }
    if compare is not None:
        out["compared"] = trained(work / "deployment_compared", compare)[0]
    return out

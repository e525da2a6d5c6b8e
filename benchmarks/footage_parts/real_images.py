"""A detector from a folder of real pictures: train on a few, score on the rest.

The pictures are `benchmarks/data/robocup_msl` (RoboCup MSL robots, Apache-2.0; its
README says where from): `camservo train detector --images` on `train/` (10 labelled
pictures, class 1 the robot), then the exported whole-frame model on every picture of
`test/`. A detection matches a robot's box at IoU 0.5 or more, greedily by score; recall
is matched robots over robots, precision matched detections over detections, the centre
error the median distance between matched box centres. The detector is the deployment's
whole-frame search, both passes (`load_whole_frame_detector`); `full_scale_only` scores
its first pass alone. whole_frame_ms_1080p times the same weights exported for a
1920x1080 camera (searched at search_max_px, and at half that) on a test picture scaled
to 1920x1080: resize, networks and boxes, the median of 30 runs after 3.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np

from camservo.deployment import open_deployment
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.detector import Detection, Detector, OnnxDetector, TwoScaleDetector
from camservo.detect.sources import folder_images
from camservo.detect.steps import (
    DetectorInput,
    half_scale_wh,
    load_whole_frame_detector,
    train_detector,
)
from camservo.detect.yolo import export_onnx
from camservo.errors import CamservoError
from camservo.types import Box, Frame

DATA = Path(__file__).resolve().parents[1] / "data" / "robocup_msl"
DATASET = "RoboCup MSL robots from a robot's camera (github.com/andrepool/robocup_ml 20190606/r4)"
LICENCE = "Apache-2.0 (Copyright 2019-2024 Andre Pool)"
ROBOT_CLASS = 1
IOU = 0.5


def matches(dets: list[Detection], robots: tuple[Box, ...]) -> list[tuple[Detection, Box]]:
    """Greedily by score, each detection with the free robot box it overlaps most, where
    that is IoU or more."""
    free, pairs = list(robots), []
    for d in sorted(dets, key=lambda d: -d.score):
        best = max(free, key=lambda b: b.iou(d.box), default=None)
        if best is not None and best.iou(d.box) >= IOU:
            free.remove(best)
            pairs.append((d, best))
    return pairs


def score(detector: Detector, test_dir: Path) -> dict[str, float | int]:
    robots = found = detections = 0
    centre_err: list[float] = []
    for n, im in enumerate(folder_images(str(test_dir), [ROBOT_CLASS])):
        dets = detector.detect(Frame(image_bgr=im.load(), t_s=float(n), index=n))
        detections += len(dets)
        robots += len(im.boxes)
        for d, robot in matches(dets, im.boxes):
            found += 1
            (du, dv), (bu, bv) = d.box.centre_px, robot.centre_px
            centre_err.append(float(np.hypot(du - bu, dv - bv)))
    return {
        "test_images": n + 1,
        "test_robots": robots,
        "recall50": round(found / max(1, robots), 4),
        "precision50": round(found / max(1, detections), 4),
        "centre_err_px": round(float(np.median(centre_err)), 2) if centre_err else None,
    }


def whole_frame_ms_1080p(
    detector_dir: Path, cfg: DetectorTrainConfig, picture: Path, work: Path
) -> float:
    s = min(1.0, cfg.search_max_px / 1920)
    wh = (round(1920 * s), round(1080 * s))
    weights = detector_dir / "detector.pt"
    full = export_onnx(weights, wh, work / "detector_1080p.onnx")
    half = export_onnx(weights, half_scale_wh(wh), work / "detector_1080p_half.onnx")
    largest_px = json.loads((detector_dir / "metrics.json").read_text())["largest_robot_px"]
    image = cv2.imread(str(picture))
    detector = TwoScaleDetector(
        OnnxDetector(full, conf=cfg.conf, iou=cfg.iou),
        OnnxDetector(half, conf=cfg.conf, iou=cfg.iou),
        largest_px * 1920 / max(image.shape[:2]),
        cfg.iou,
    )
    frame = Frame(image_bgr=cv2.resize(image, (1920, 1080)), t_s=0.0, index=0)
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
    full_only = score(OnnxDetector(onnx), DATA / "test")
    return (
        {
            "model": cfg.model,
            **score(load_whole_frame_detector(deploy), DATA / "test"),
            "full_scale_only": {k: full_only[k] for k in ("recall50", "precision50")},
            "val_map50": round(metrics["map50"], 4),
            "train_s": round(metrics["train_s"], 1),
            "epochs": metrics["epochs"],
            "crop_px": metrics["crop_px"],
            "window_px": metrics["window_px"],
            "step_failed": None if summary is not None else failure,
            "hard_negatives": metrics.get("hard_negatives"),
        },
        deploy.detector_dir,
        cfg,
    )


def measure(work: Path, settings: dict, compare: dict | None) -> dict[str, object]:
    """The detector from settings on the real pictures; compare (other settings, say
    from random weights) trained and scored the same way beside it."""
    work.mkdir(parents=True, exist_ok=True)
    result, detector_dir, cfg = trained(work / "deployment", settings)
    picture = sorted((DATA / "test").glob("*.jpg"))[0]
    out = {
        "dataset": DATASET,
        "licence": LICENCE,
        "train_images": len(list((DATA / "train").glob("*.jpg"))),
        **result,
        "whole_frame_ms_1080p": whole_frame_ms_1080p(detector_dir, cfg, picture, work),
        "settings": settings,
    }
    if compare is not None:
        out["compared"] = trained(work / "deployment_compared", compare)[0]
    return out

"""`camservo label orientation` and `camservo train orientation`, on a deployment."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camservo.config import write_config
from camservo.errors import CamservoError
from camservo.events import EventSink, Progress, Result, ignore
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig, OrientTrainConfig
from camservo.orient.crops import square_crop
from camservo.orient.dataset import CropDataset, plain_transform
from camservo.orient.estimator import export_onnx
from camservo.orient.labels import box_track_labels, label_coverage
from camservo.orient.metrics import error_summary
from camservo.orient.splits import time_splits
from camservo.orient.train import predict, train_orientation
from camservo.paths import DeploymentPaths as Deployment
from camservo.types import Box

STEP = "train_orientation"


@dataclass(frozen=True)
class OrientationLabels:
    times_s: np.ndarray  # (N,) every frame of the wander recording
    boxes_xyxy_px: np.ndarray  # (N, 4), NaN where the robot was not detected
    phi_rad: np.ndarray  # (N,), NaN where there is no label

    @property
    def labelled(self) -> np.ndarray:
        return np.flatnonzero(np.isfinite(self.phi_rad))

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, times_s=self.times_s, boxes_xyxy_px=self.boxes_xyxy_px, phi_rad=self.phi_rad)

    @classmethod
    def load(cls, path: Path) -> OrientationLabels:
        if not Path(path).is_file():
            raise CamservoError(
                f"{str(path)!r} does not exist; run `camservo label orientation` first"
            )
        with np.load(path) as data:
            return cls(data["times_s"], data["boxes_xyxy_px"], data["phi_rad"])


def _turning_frames(times_s: np.ndarray, commands: list, pad_s: float) -> np.ndarray:
    """Frames at which a turn on the spot was commanded, or ended less than pad_s ago."""
    turn_times = np.array([t for t, tw in commands if tw.omega_radps != 0.0])
    if turn_times.size == 0:
        return np.zeros(len(times_s), bool)
    # The latest turn command at or before each frame; within pad_s it still counts.
    k = np.searchsorted(turn_times, times_s, side="right") - 1
    return (k >= 0) & (times_s - turn_times[np.maximum(k, 0)] <= pad_s)


@dataclass(frozen=True)
class WanderTrack:
    """What the labels are made from: the detected boxes and the commands of a wander."""

    path: Path
    times_s: np.ndarray  # (N,)
    boxes_xyxy_px: np.ndarray  # (N, 4), NaN where the robot was not detected
    commands: list

    def labels(self, cfg: OrientLabelConfig) -> OrientationLabels:
        turning = _turning_frames(self.times_s, self.commands, cfg.turn_pad_s)
        phi = box_track_labels(self.times_s, self.boxes_xyxy_px, turning, cfg)
        return OrientationLabels(self.times_s, self.boxes_xyxy_px, phi)


def read_wander_track(deploy: Deployment) -> WanderTrack:
    path = deploy.require(deploy.wander_recording, "camservo wander")
    with Recording(path) as rec:
        times_s = rec.times_s.copy()
        detections = rec.detections()
        commands = rec.commands()
    if len(times_s) == 0:
        raise CamservoError(f"wander recording {str(path)!r} has no frames")
    if len(detections) != len(times_s):
        raise CamservoError(f"wander recording {str(path)!r} lacks a detection for every frame")
    boxes = np.full((len(times_s), 4), np.nan)
    for i, (_, box, _) in enumerate(detections):
        if box is not None:
            boxes[i] = box.xyxy_px
    return WanderTrack(Path(path), times_s, boxes, commands)


def label_orientation(
    deploy: Deployment,
    cfg: OrientLabelConfig,
    track: WanderTrack | None = None,
    events: EventSink = ignore,
) -> OrientationLabels:
    """Label the deployment's wander and save the labels; track: the wander, if read already."""
    track = track or read_wander_track(deploy)
    labels = track.labels(cfg)
    if labels.labelled.size == 0:
        raise CamservoError(f"wander recording {str(track.path)!r} gave no labelled frames")
    labels.save(deploy.orientation_labels)
    coverage = label_coverage(labels.phi_rad, labels.boxes_xyxy_px)
    message = (
        f"labelled {labels.labelled.size} of {len(labels.times_s)} frames (interval "
        f"{cfg.interval_s:g} s, at least {cfg.min_move_box:g} box sizes of motion); "
        f"{coverage.summary()}: {deploy.orientation_labels}"
    )
    figures = {
        "labelled_frames": int(labels.labelled.size),
        "frames": len(labels.times_s),
        **coverage.figures(),
    }
    events(Result("label_orientation", figures, message))
    return labels


def crop_cache(
    deploy: Deployment,
    labels: OrientationLabels,
    crop_px: int,
    margin: float,
    events: EventSink = ignore,
) -> np.ndarray:
    """Crops of every labelled frame, decoded and cropped once, cached on disk.

    The cache is named after the labelled frames and their boxes, so labels made with
    other settings get crops of their own.
    """
    idx = labels.labelled
    key = hashlib.sha1(idx.tobytes() + labels.boxes_xyxy_px[idx].tobytes()).hexdigest()[:10]
    path = deploy.orient_dir / f"crops_{crop_px}px_m{margin:g}_{key}.npy"
    if path.is_file():
        crops = np.load(path, mmap_mode="r")
        if len(crops) == len(idx):
            return np.asarray(crops)
    crops = np.empty((len(idx), crop_px, crop_px, 3), np.uint8)
    with Recording(deploy.wander_recording) as rec:
        for k, i in enumerate(idx):
            if k % 200 == 0:
                events(Progress(STEP, "frames cropped", k, len(idx)))
            crops[k] = square_crop(
                rec.frame(int(i)).image_bgr, Box.from_xyxy(labels.boxes_xyxy_px[i]), margin, crop_px
            )
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f"{path.stem}.partial.npy")  # never a half-written cache
    np.save(partial, crops)
    partial.replace(path)
    return crops


def train_orientation_step(
    deploy: Deployment,
    cfg: OrientTrainConfig,
    name: str = "model",
    labels: OrientationLabels | None = None,
    events: EventSink = ignore,
) -> dict[str, object]:
    """Train one model on the deployment's labels (or on labels given); returns its metrics."""
    labels = labels or OrientationLabels.load(deploy.orientation_labels)
    crops = crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin, events)
    phi = labels.phi_rad[labels.labelled]
    times = labels.times_s[labels.labelled]
    splits = time_splits(times, cfg.test_minutes, cfg.val_share, cfg.scarce_minutes)
    out = deploy.orient_dir / name
    events(Progress(STEP, f"epochs of {name}", 0, cfg.epochs))

    def on_epoch(epoch: int, epochs: int, val: dict[str, float]) -> None:
        median = val.get("median_deg", float("nan"))
        events(Progress(STEP, f"epochs of {name} (val {median:.2f} deg)", epoch, epochs))

    result = train_orientation(
        crops, phi, splits.train, splits.val, cfg, out, on_epoch, deploy.orient_dir, events
    )
    onnx = export_onnx(result.checkpoint, out / "orientation.onnx")
    test = {}
    if len(splits.test):
        from torch.utils.data import DataLoader

        from camservo.orient.estimator import load_checkpoint

        loader = DataLoader(
            CropDataset(crops[splits.test], phi[splits.test], plain_transform()),
            batch_size=cfg.batch * 2,
        )
        test = error_summary(predict(load_checkpoint(result.checkpoint), loader), phi[splits.test])
    metrics = {
        "checkpoint": str(result.checkpoint),
        "onnx": str(onnx),
        "best_epoch": result.best_epoch,
        "train_frames": len(splits.train),
        "val_frames": len(splits.val),
        "test_frames": len(splits.test),
        "val_vs_labels": result.val,
        "test_vs_labels": test,
        "train_min": result.train_s / 60.0,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    write_config(cfg, out / "orient_config.yaml")
    median = (test or {}).get("median_deg", float("nan"))
    message = (
        f"orientation model {name}: test median {median:.2f} deg against the labels, "
        f"trained in {metrics['train_min']:.1f} min: {onnx}"
    )
    events(Result(STEP, metrics, message))
    return metrics

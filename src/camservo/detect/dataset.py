"""The detector's training set in the YOLO folder layout, from the labelled spin frames.

Training uses crops at the camera's full resolution rather than whole frames shrunk to
the network's input: the detector then runs on whole frames at full resolution (a fully
convolutional network does not mind the larger input) and sees the robot at the very
scale it learned it, for the same training cost as a shrunk frame. Train and validation
are split by spin, never by frame: neighbouring frames are near copies.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from camservo.detect.config import DetectorTrainConfig
from camservo.errors import CamservoError
from camservo.io.recording import Recording
from camservo.spin.schema import SpinLabels
from camservo.types import Box

CLASS_NAMES = {0: "robot"}


@dataclass(frozen=True)
class DatasetSummary:
    data_yaml: Path
    train_images: int
    val_images: int
    train_spins: list[int]
    val_spins: list[int]


def split_spins(n_spins: int, val_spins: int) -> tuple[list[int], list[int]]:
    """The last val_spins spins validate, the rest train."""
    if val_spins >= n_spins:
        raise CamservoError(f"{val_spins} validation spins leave none of the {n_spins} to train on")
    spins = list(range(n_spins))
    return spins[: n_spins - val_spins], spins[n_spins - val_spins :]


def yolo_label(box: Box, origin: tuple[int, int], crop_wh: tuple[int, int]) -> str:
    """One YOLO label line: class, centre and size normalised to the crop."""
    ox, oy = origin
    w, h = crop_wh
    cu, cv = box.centre_px
    return (
        f"0 {(cu - ox) / w:.6f} {(cv - oy) / h:.6f} {box.width_px / w:.6f} {box.height_px / h:.6f}"
    )


def robot_crop_origin(
    box: Box, image_wh: tuple[int, int], crop_wh: tuple[int, int], rng: np.random.Generator
) -> tuple[int, int]:
    """A random crop position that holds the whole box (or as much as fits)."""
    (iw, ih), (cw, ch) = image_wh, crop_wh
    lo_u, hi_u = int(np.ceil(box.u2)) - cw, int(box.u1)
    lo_v, hi_v = int(np.ceil(box.v2)) - ch, int(box.v1)
    if lo_u > hi_u:  # the box is wider than the crop: centre it
        lo_u = hi_u = int(box.centre_px[0] - cw / 2)
    if lo_v > hi_v:
        lo_v = hi_v = int(box.centre_px[1] - ch / 2)
    u = int(rng.integers(max(0, lo_u), max(0, min(hi_u, iw - cw)) + 1))
    v = int(rng.integers(max(0, lo_v), max(0, min(hi_v, ih - ch)) + 1))
    return min(u, iw - cw), min(v, ih - ch)


def background_crop_origin(
    box: Box, image_wh: tuple[int, int], crop_wh: tuple[int, int], rng: np.random.Generator
) -> tuple[int, int] | None:
    """A random crop that does not touch the robot's box, if one exists after a few tries."""
    (iw, ih), (cw, ch) = image_wh, crop_wh
    for _ in range(20):
        u, v = int(rng.integers(0, iw - cw + 1)), int(rng.integers(0, ih - ch + 1))
        if u + cw <= box.u1 or u >= box.u2 or v + ch <= box.v1 or v >= box.v2:
            return u, v
    return None


def build_dataset(
    recording: Path, labels: SpinLabels, cfg: DetectorTrainConfig, out: Path
) -> DatasetSummary:
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    rng = np.random.default_rng(cfg.seed)
    n_spins = max(f.spin for f in labels.frames) + 1
    train_spins, val_spins = split_spins(n_spins, cfg.val_spins)
    image_wh = tuple(labels.image_wh)
    crop_wh = (min(cfg.crop_px, image_wh[0]), min(cfg.crop_px, image_wh[1]))
    counts = {"train": 0, "val": 0}
    for split in counts:
        (out / "images" / split).mkdir(parents=True)
        (out / "labels" / split).mkdir(parents=True)

    def write(split: str, name: str, crop: np.ndarray, label: str) -> None:
        cv2.imwrite(
            str(out / "images" / split / f"{name}.jpg"), crop, [cv2.IMWRITE_JPEG_QUALITY, 95]
        )
        (out / "labels" / split / f"{name}.txt").write_text(label + ("\n" if label else ""))
        counts[split] += 1

    with Recording(recording) as rec:
        for n, item in enumerate(labels.frames):
            if n % cfg.frame_stride:
                continue
            split = "val" if item.spin in val_spins else "train"
            image = rec.frame(item.frame).image_bgr
            box = Box.from_xyxy(item.box_xyxy_px)
            for k in range(cfg.crops_per_frame):
                u, v = robot_crop_origin(box, image_wh, crop_wh, rng)
                crop = image[v : v + crop_wh[1], u : u + crop_wh[0]]
                clipped = Box(
                    max(box.u1, u),
                    max(box.v1, v),
                    min(box.u2, u + crop_wh[0]),
                    min(box.v2, v + crop_wh[1]),
                )
                write(split, f"f{item.frame:06d}_{k}", crop, yolo_label(clipped, (u, v), crop_wh))
            if rng.random() < cfg.background_crops:
                origin = background_crop_origin(box, image_wh, crop_wh, rng)
                if origin is not None:
                    u, v = origin
                    write(
                        split,
                        f"f{item.frame:06d}_bg",
                        image[v : v + crop_wh[1], u : u + crop_wh[0]],
                        "",
                    )
    data_yaml = out / "data.yaml"
    data_yaml.write_text(
        yaml.safe_dump(
            {
                "path": str(out.resolve()),
                "train": "images/train",
                "val": "images/val",
                "names": CLASS_NAMES,
            }
        )
    )
    return DatasetSummary(data_yaml, counts["train"], counts["val"], train_spins, val_spins)

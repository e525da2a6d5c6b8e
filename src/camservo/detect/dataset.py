"""The detector's training set in the YOLO folder layout, from labelled pictures.

Training uses crops at the camera's full resolution rather than whole frames shrunk to
the network's input: the detector then runs on whole frames at full resolution (a fully
convolutional network does not mind the larger input) and sees the robot at the very
scale it learned it, for the same training cost as a shrunk frame. A frame larger than
the whole-frame search (`search_max_px`) is searched shrunk, so it also gives crops of
the shrunk frame: the robot at the search's scale. Train and validation are split by
group (a spin, a video's stretch, a picture), never by frame: neighbouring frames are
near copies. Every picture whose boxes a person drew is used, whatever the stride.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from camservo.detect.config import (
    CROP_ROBOT_SIZES,
    ONE_CLASS,
    WINDOW_ROBOT_SIZES,
    DetectorTrainConfig,
    robot_sized_px,
)
from camservo.detect.sources import LabelledImage, robot_size_px
from camservo.errors import CamservoError
from camservo.types import Box


def yolo_label(box: Box, origin: tuple[int, int], crop_wh: tuple[int, int], cls: int = 0) -> str:
    """One YOLO label line: class, centre and size normalised to the crop."""
    ox, oy = origin
    w, h = crop_wh
    cu, cv = box.centre_px
    return (
        f"{cls} {(cu - ox) / w:.6f} {(cv - oy) / h:.6f} "
        f"{box.width_px / w:.6f} {box.height_px / h:.6f}"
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
    return _between(lo_u, hi_u, iw - cw, rng), _between(lo_v, hi_v, ih - ch, rng)


def _between(lo: int, hi: int, top: int, rng: np.random.Generator) -> int:
    """A random integer in [lo, hi] clamped to [0, top]: a box at the edge keeps a range."""
    lo = min(max(lo, 0), max(top, 0))
    hi = min(max(hi, lo), max(top, 0))
    return int(rng.integers(lo, hi + 1))


# A robot cut by a crop's edge is labelled if this share of its box is inside; less of
# it is too little to learn from, and leaving it out costs less than a wrong label.
MIN_VISIBLE_SHARE = 0.4


@dataclass(frozen=True)
class DatasetSummary:
    data_yaml: Path
    train_images: int
    val_images: int
    train_groups: list[int]
    val_groups: list[int]
    crop_px: int
    window_px: int
    robot_px: float
    largest_px: float


def split_groups(groups: list[int], val_groups: int) -> tuple[list[int], list[int]]:
    """The last val_groups groups validate, the rest train."""
    if val_groups >= len(groups):
        raise CamservoError(
            f"{val_groups} held-out groups leave none of the {len(groups)} to train on"
        )
    return groups[: len(groups) - val_groups], groups[len(groups) - val_groups :]


def split_spins(n_spins: int, val_spins: int) -> tuple[list[int], list[int]]:
    """The last val_spins spins validate, the rest train."""
    if val_spins >= n_spins:
        raise CamservoError(f"{val_spins} validation spins leave none of the {n_spins} to train on")
    return split_groups(list(range(n_spins)), val_spins)


def shuffled_split(groups: list[int], share: float, seed: int) -> tuple[list[int], list[int]]:
    """A seeded random share of the groups validates (one at least), the rest train."""
    if len(groups) < 2:
        raise CamservoError(f"{len(groups)} picture: one to train on and one to validate at least")
    order = list(np.random.default_rng(seed).permutation(groups))
    n_val = min(len(groups) - 1, max(1, round(share * len(groups))))
    return sorted(int(g) for g in order[n_val:]), sorted(int(g) for g in order[:n_val])


def crop_labels(
    boxes: tuple[Box, ...], origin: tuple[int, int], crop_wh: tuple[int, int], cls: int = 0
) -> str:
    """YOLO label lines (of class cls) for the boxes enough of which lies inside the crop."""
    u, v = origin
    lines = []
    for box in boxes:
        inside = Box(box.u1 - u, box.v1 - v, box.u2 - u, box.v2 - v).clipped(crop_wh)
        if inside is None or inside.width_px < 1 or inside.height_px < 1:
            continue
        share = inside.area_px2 / box.area_px2
        if share >= MIN_VISIBLE_SHARE:
            lines.append(yolo_label(inside, (0, 0), crop_wh, cls))
    return "\n".join(lines)


def _scaled(boxes: tuple[Box, ...], s: float) -> tuple[Box, ...]:
    return tuple(Box(b.u1 * s, b.v1 * s, b.u2 * s, b.v2 * s) for b in boxes)


def _crops(
    image: np.ndarray,
    boxes: tuple[Box, ...],
    others: tuple[Box, ...],
    crop_px: int,
    n: int,
    background: float,
    rng: np.random.Generator,
    cls: int = 0,
) -> list[tuple[np.ndarray, str]]:
    """n crops around a robot (each a random one) and, for a share background of them,
    crops of the rest: half of them around a thing labelled as not the robot, if any, the
    others without any robot (one at least for a picture without one)."""
    h, w = image.shape[:2]
    crop_wh = (min(crop_px, w), min(crop_px, h))
    origins = [
        robot_crop_origin(boxes[int(rng.integers(len(boxes)))], (w, h), crop_wh, rng)
        for _ in range(n if boxes else 0)
    ]
    # A share of all crops, not one a picture: crops around robots never show the parts of
    # the picture far from them (a lens' dark corners, people at the side), which the
    # whole-frame search then takes for robots.
    for _ in range(int(rng.binomial(n, background)) if boxes else 1):
        if others and rng.random() < 0.5:
            other = others[int(rng.integers(len(others)))]
            origins.append(robot_crop_origin(other, (w, h), crop_wh, rng))
        elif (origin := _background_origin(boxes, (w, h), crop_wh, rng)) is not None:
            origins.append(origin)
    return [
        (image[v : v + crop_wh[1], u : u + crop_wh[0]], crop_labels(boxes, (u, v), crop_wh, cls))
        for u, v in origins
    ]


def view_scales(image_hw: tuple[int, ...], cfg: DetectorTrainConfig) -> list[float]:
    """The scales a picture of image_hw is cropped at: its own, and the whole-frame
    search's where that is smaller."""
    s = cfg.search_max_px / max(image_hw[:2])
    return [1.0, s] if s < 1 else [1.0]


def views(image: np.ndarray, cfg: DetectorTrainConfig) -> list[tuple[str, np.ndarray, float]]:
    """The picture at each of its view_scales: (tag, view, its scale)."""
    h, w = image.shape[:2]
    out = [("", image, 1.0)]
    for s in view_scales(image.shape, cfg)[1:]:
        small = cv2.resize(image, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
        out.append(("s", small, s))
    return out


def _write_crop(out: Path, split: str, stem: str, crop: np.ndarray, label: str) -> None:
    cv2.imwrite(str(out / "images" / split / f"{stem}.jpg"), crop, [cv2.IMWRITE_JPEG_QUALITY, 95])
    (out / "labels" / split / f"{stem}.txt").write_text(label + ("\n" if label else ""))


def add_crops_around(
    data: DatasetSummary,
    found: list[tuple[LabelledImage, tuple[Box, ...]]],
    cfg: DetectorTrainConfig,
    per_box: int,
) -> int:
    """per_box training crops, at each view's scale, around each of the boxes found on
    a picture (and labelled with its robots); how many were added."""
    out, rng, added = data.data_yaml.parent, np.random.default_rng(cfg.seed + 1), 0
    for im, boxes in found:
        for tag, view, s in views(im.load(), cfg):
            h, w = view.shape[:2]
            crop_wh = (min(data.crop_px, w), min(data.crop_px, h))
            robots = _scaled(im.boxes, s)
            for j, box in enumerate(_scaled(boxes, s)):
                for k in range(per_box):
                    u, v = robot_crop_origin(box, (w, h), crop_wh, rng)
                    crop = view[v : v + crop_wh[1], u : u + crop_wh[0]]
                    label = crop_labels(robots, (u, v), crop_wh, im.cls)
                    _write_crop(out, "train", f"{im.name}{tag}_hard{j}_{k}", crop, label)
                    added += 1
    return added


def _background_origin(
    boxes: tuple[Box, ...],
    image_wh: tuple[int, int],
    crop_wh: tuple[int, int],
    rng: np.random.Generator,
) -> tuple[int, int] | None:
    (iw, ih), (cw, ch) = image_wh, crop_wh
    for _ in range(20):
        u, v = int(rng.integers(0, iw - cw + 1)), int(rng.integers(0, ih - ch + 1))
        if all(u + cw <= b.u1 or u >= b.u2 or v + ch <= b.v1 or v >= b.v2 for b in boxes):
            return u, v
    return None


def used_pictures(images: list[LabelledImage], cfg: DetectorTrainConfig) -> list[LabelledImage]:
    """Every drawn picture; of the interpolated ones every cfg.frame_stride-th, and of
    those at most cfg.max_frames_per_spin per group, spread evenly over it."""
    strided = [im for n, im in enumerate(images) if im.drawn or n % cfg.frame_stride == 0]
    if not cfg.max_frames_per_spin:
        return strided
    by_group: dict[int, list[int]] = {}
    for n, im in enumerate(strided):
        if not im.drawn:
            by_group.setdefault(im.group, []).append(n)
    kept = {n for n, im in enumerate(strided) if im.drawn}
    for ns in by_group.values():
        picks = np.linspace(0, len(ns) - 1, min(len(ns), cfg.max_frames_per_spin))
        kept.update(ns[int(k)] for k in np.round(picks))
    return [strided[n] for n in sorted(kept)]


def build_dataset(
    images: list[LabelledImage],
    cfg: DetectorTrainConfig,
    out: Path,
    split: tuple[list[int], list[int]],
    names: tuple[str, ...] = ONE_CLASS,
) -> DatasetSummary:
    """Crops of the pictures in Ultralytics' layout, split by group (train, val); each
    picture's boxes are of its class (LabelledImage.cls), one of names."""
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    rng = np.random.default_rng(cfg.seed)
    robot_px, largest_px = robot_size_px(images)
    # The nearest robot must fit a crop whole too.
    crop_px = cfg.crop_px or max(
        robot_sized_px(robot_px, CROP_ROBOT_SIZES), robot_sized_px(largest_px, 1.0)
    )
    window_px = cfg.window_px or robot_sized_px(robot_px, WINDOW_ROBOT_SIZES)
    train_groups, val_groups = split
    val_set = set(val_groups)
    used = used_pictures(images, cfg)
    n_train = sum(1 for im in used if im.group not in val_set and im.boxes)
    per_frame = max(cfg.crops_per_frame, math.ceil(cfg.min_epoch_crops / max(1, n_train)))
    counts = {"train": 0, "val": 0}
    for name in counts:
        (out / "images" / name).mkdir(parents=True)
        (out / "labels" / name).mkdir(parents=True)
    for im in used:
        name = "val" if im.group in val_set else "train"
        for tag, view, s in views(im.load(), cfg):
            boxes, others = _scaled(im.boxes, s), _scaled(im.others, s)
            share = cfg.background_crops
            crops = _crops(view, boxes, others, crop_px, per_frame, share, rng, im.cls)
            for k, (crop, label) in enumerate(crops):
                _write_crop(out, name, f"{im.name}{tag}_{k}", crop, label)
                counts[name] += 1
    if counts["val"] == 0 or counts["train"] == 0:
        raise CamservoError(
            f"the detector's dataset has {counts['train']} training and {counts['val']} "
            "validation crops: it needs both; label more pictures"
        )
    data_yaml = out / "data.yaml"
    data_yaml.write_text(
        yaml.safe_dump(
            {
                "path": str(out.resolve()),
                "train": "images/train",
                "val": "images/val",
                "names": dict(enumerate(names)),
            }
        )
    )
    return DatasetSummary(
        data_yaml,
        counts["train"],
        counts["val"],
        train_groups,
        val_groups,
        crop_px,
        window_px,
        robot_px,
        largest_px,
    )

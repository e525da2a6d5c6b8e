"""What the detector learns from: labelled pictures, from a spin, a folder or a video.

Each source gives `LabelledImage`s: a picture (read when needed), the robots' boxes on it,
the group it belongs to, whether a person drew its boxes, and boxes of things labelled as
not the robot (a folder's other classes). The dataset splits by group, never by picture,
since neighbouring frames are near copies:

- spins: a group per spin, the operator's boxes on its first and last frame;
- a folder (or glob) of images with YOLO labels: a group per picture, all drawn; a label
  file sits beside its image or under a `labels/` folder in place of `images/`, as
  Ultralytics lays datasets out; a picture without one shows no robot; boxes of classes
  other than the robot's are things the detector must learn to leave alone;
- a video with boxes drawn on a few frames (`camservo.video_boxes`): the boxes between
  two drawn frames interpolated edge by edge, as a spin's are; a group per stretch.
"""

from __future__ import annotations

import glob
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from camservo.errors import CamservoError
from camservo.io.footage import IMAGE_SUFFIXES, VideoFootage
from camservo.io.recording import Recording
from camservo.spin.schema import BoxXyxy, SpinLabels, check_box
from camservo.types import Box

# Past this many frames between two drawn ones a video's robot may have done anything:
# the stretch is not interpolated (its drawn frames still count).
MAX_GAP_FRAMES = 600


@dataclass(frozen=True)
class LabelledImage:
    name: str
    group: int
    boxes: tuple[Box, ...]
    drawn: bool  # a person drew these boxes: never dropped by the frame stride
    load: Callable[[], np.ndarray]
    others: tuple[Box, ...] = ()  # labelled, and not the robot (people, say)
    cls: int = 0  # the boxes' class: their robot model, where the detector learns several


def spin_images(rec: Recording, labels: SpinLabels) -> list[LabelledImage]:
    """The labelled frames of an open spin recording; each spin's first and last are drawn."""
    drawn: set[int] = set()
    for spin in {f.spin for f in labels.frames}:
        frames = [f.frame for f in labels.frames if f.spin == spin]
        drawn |= {min(frames), max(frames)}
    return [
        LabelledImage(
            f"f{f.frame:06d}",
            f.spin,
            (Box.from_xyxy(f.box_xyxy_px),),
            f.frame in drawn,
            lambda i=f.frame: rec.frame(i).image_bgr,
        )
        for f in labels.frames
    ]


def _label_file(image: Path) -> Path | None:
    beside = image.with_suffix(".txt")
    if beside.is_file():
        return beside
    parts = list(image.parts)
    if "images" in parts:
        k = len(parts) - 1 - parts[::-1].index("images")
        under = Path(*parts[:k], "labels", *parts[k + 1 :]).with_suffix(".txt")
        if under.is_file():
            return under
    return None


def _read_image(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise CamservoError(f"image {str(path)!r} cannot be decoded")
    return image


def yolo_boxes(
    label_file: Path, image_wh: tuple[int, int], classes: frozenset[int] | None
) -> tuple[tuple[Box, ...], tuple[Box, ...]]:
    """The boxes of one YOLO label file in pixels: (those of classes, the others'); classes
    None: every class is the robot."""
    w, h = image_wh
    boxes: list[Box] = []
    others: list[Box] = []
    for n, line in enumerate(label_file.read_text().splitlines(), 1):
        if not line.strip():
            continue
        fields = line.split()
        try:
            cls, cx, cy, bw, bh = int(fields[0]), *map(float, fields[1:5])
        except (ValueError, IndexError):
            raise CamservoError(
                f"labels {str(label_file)!r} line {n}: want 'class cx cy w h', got {line!r}"
            ) from None
        if not all(math.isfinite(x) and 0 <= x <= 1 for x in (cx, cy, bw, bh)):
            raise CamservoError(
                f"labels {str(label_file)!r} line {n}: centre and size must be in [0, 1]"
            )
        box = Box(
            max(0.0, (cx - bw / 2) * w),
            max(0.0, (cy - bh / 2) * h),
            min(float(w), (cx + bw / 2) * w),
            min(float(h), (cy + bh / 2) * h),
        )
        if box.width_px >= 1 and box.height_px >= 1:
            (boxes if classes is None or cls in classes else others).append(box)
    return tuple(boxes), tuple(others)


def _image_paths(source: str) -> list[Path]:
    if any(ch in source for ch in "*?["):
        paths = [Path(p) for p in glob.glob(source, recursive=True)]
    else:
        folder = Path(source)
        if not folder.is_dir():
            raise CamservoError(f"images {source!r}: no such folder")
        paths = list(folder.rglob("*"))
    return sorted(p for p in paths if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())


def folder_images(source: str, classes: Iterable[int] | None = None) -> list[LabelledImage]:
    """Every image of a folder or glob with its YOLO labels (class ids in classes)."""
    wanted = None if classes is None else frozenset(classes)
    paths = _image_paths(source)
    if not paths:
        raise CamservoError(f"images {source!r}: no jpg or png file there")
    images = []
    for n, path in enumerate(paths):
        label_file = _label_file(path)
        boxes: tuple[Box, ...] = ()
        others: tuple[Box, ...] = ()
        if label_file is not None:
            # Reading the picture only for its size keeps memory flat on large folders.
            h, w = _read_image(path).shape[:2]
            boxes, others = yolo_boxes(label_file, (w, h), wanted)
        images.append(
            LabelledImage(path.stem, n, boxes, True, lambda p=path: _read_image(p), others)
        )
    if not any(im.boxes for im in images):
        which = "" if wanted is None else f" of class {sorted(wanted)}"
        raise CamservoError(
            f"images {source!r}: no label file with a box{which} beside or under labels/ "
            f"for any of {len(paths)} images"
        )
    return images


class DrawnFrame(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    frame: int = Field(ge=0)
    box_xyxy_px: BoxXyxy


class VideoBoxes(BaseModel):
    """A video's drawn boxes: `{"schema": "camservo.video_boxes", "version": 1,
    "image_wh": [w, h], "frames": [{"frame": 0, "box_xyxy_px": [u1, v1, u2, v2]}, ...]}`."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False
    )
    schema_name: Literal["camservo.video_boxes"] = Field("camservo.video_boxes", alias="schema")
    version: Literal[1] = 1
    image_wh: tuple[int, int]
    frames: list[DrawnFrame] = Field(min_length=2)

    @model_validator(mode="after")
    def _check(self) -> VideoBoxes:
        indexes = [f.frame for f in self.frames]
        if indexes != sorted(set(indexes)):
            raise ValueError("frames must be in order, each frame once")
        for f in self.frames:
            check_box(f"frame {f.frame} box_xyxy_px", f.box_xyxy_px, self.image_wh)
        return self


def load_video_boxes(path: Path) -> VideoBoxes:
    try:
        return VideoBoxes.model_validate(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        raise CamservoError(f"video boxes {str(path)!r}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CamservoError(f"video boxes {str(path)!r}: not JSON ({exc})") from None
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise CamservoError(f"video boxes {str(path)!r}: {where}: {first['msg']}") from None


def interpolated_boxes(drawn: VideoBoxes) -> dict[int, tuple[Box, int, bool]]:
    """frame -> (box, stretch, drawn) for the drawn frames and those between close pairs."""
    out: dict[int, tuple[Box, int, bool]] = {}
    for k, (a, b) in enumerate(zip(drawn.frames, drawn.frames[1:], strict=False)):
        out[a.frame] = (Box.from_xyxy(a.box_xyxy_px), k, True)
        n = b.frame - a.frame
        if n > MAX_GAP_FRAMES:
            continue
        xa, xb = np.array(a.box_xyxy_px), np.array(b.box_xyxy_px)
        for i in range(1, n):
            out[a.frame + i] = (Box.from_xyxy(xa + (xb - xa) * (i / n)), k, False)
    last = drawn.frames[-1]
    out[last.frame] = (Box.from_xyxy(last.box_xyxy_px), max(0, len(drawn.frames) - 2), True)
    return out


def video_images(video: Path, boxes_file: Path) -> list[LabelledImage]:
    """The video's frames that have a box, decoded once, in order (kept as JPEG in memory)."""
    drawn = load_video_boxes(boxes_file)
    boxes = interpolated_boxes(drawn)
    images = []
    footage = VideoFootage(Path(video))
    try:
        for index in range(max(boxes) + 1):
            try:
                frame = footage.read()
            except StopIteration:
                break
            if index not in boxes:
                continue
            if frame.size_wh != drawn.image_wh:
                raise CamservoError(
                    f"video {str(video)!r} is {frame.size_wh[0]}x{frame.size_wh[1]}; "
                    f"{str(boxes_file)!r} was drawn on {drawn.image_wh[0]}x{drawn.image_wh[1]}"
                )
            box, stretch, is_drawn = boxes[index]
            _, jpeg = cv2.imencode(".jpg", frame.image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 95])
            images.append(
                LabelledImage(
                    f"f{index:06d}",
                    stretch,
                    (box,),
                    is_drawn,
                    lambda j=jpeg: cv2.imdecode(j, cv2.IMREAD_COLOR),
                )
            )
    finally:
        footage.close()
    missing = [f.frame for f in drawn.frames if f"f{f.frame:06d}" not in {i.name for i in images}]
    if missing:
        raise CamservoError(
            f"video {str(video)!r} ends before drawn frame {missing[0]} of {str(boxes_file)!r}"
        )
    return images


def robot_size_px(images: list[LabelledImage]) -> tuple[float, float]:
    """The median and the largest long side of the drawn boxes: the robot in this camera."""
    sides = [max(b.width_px, b.height_px) for im in images if im.drawn for b in im.boxes]
    if not sides:
        sides = [max(b.width_px, b.height_px) for im in images for b in im.boxes]
    if not sides:
        raise CamservoError("the detector's pictures have no box of a robot")
    return float(np.median(sides)), float(max(sides))

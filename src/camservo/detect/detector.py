"""The detector interface, the ONNX Runtime backend and the choice of the robot's box."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from camservo.detect.config import ONE_CLASS
from camservo.onnx import DetectorModelMeta, check_input, cpu_session, session_metadata
from camservo.types import Box, Frame

LETTERBOX_FILL = 114  # Ultralytics pads with this grey; the ONNX path must match it


@dataclass(frozen=True)
class Detection:
    box: Box
    score: float
    cls: int = 0  # the class: with several robot models, the model (Detector.class_names)


class Detector(abc.ABC):
    @abc.abstractmethod
    def detect(self, frame: Frame) -> list[Detection]:
        """All robot detections in a frame, best first not guaranteed."""

    @property
    def class_names(self) -> tuple[str, ...]:
        """What each class id is: the robot model, where the detector learned several."""
        return ONE_CLASS

    def reset(self) -> None:  # noqa: B027 - optional: only stateful detectors have memory
        """Forget what earlier frames showed (a new run, another camera)."""


def letterbox(
    image: np.ndarray, size_hw: tuple[int, int], fill: int = LETTERBOX_FILL
) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Resize keeping the aspect ratio, pad to size_hw centred: (image, scale, (pad_u, pad_v))."""
    h, w = image.shape[:2]
    th, tw = size_hw
    scale = min(th / h, tw / w)
    nh, nw = round(h * scale), round(w * scale)
    if (nh, nw) != (h, w):
        image = cv2.resize(image, (nw, nh), interpolation=cv2.INTER_LINEAR)
    pad_u, pad_v = (tw - nw) / 2, (th - nh) / 2
    top, left = round(pad_v - 0.1), round(pad_u - 0.1)
    out = cv2.copyMakeBorder(
        image,
        top,
        th - nh - top,
        left,
        tw - nw - left,
        cv2.BORDER_CONSTANT,
        value=(fill,) * 3,
    )
    return out, scale, (left, top)


def legacy_meta(session) -> DetectorModelMeta:
    """What an export from before the metadata was, read from its graph and camservo's code."""
    inp = session.get_inputs()[0]
    classes = int(session.get_outputs()[0].shape[1]) - 4
    return DetectorModelMeta(
        input_name=inp.name,
        input_hw=(int(inp.shape[2]), int(inp.shape[3])),
        class_names=tuple(str(i) for i in range(max(1, classes))),
    )


class OnnxDetector(Detector):
    """The exported YOLO model on ONNX Runtime: same boxes as the PyTorch path, less overhead.

    The input's size, colour order and scale come from the file's metadata (files exported
    before there was any: the graph and the defaults of DetectorModelMeta, which they
    followed); conf and iou None take the thresholds the file was exported with.
    """

    def __init__(
        self, path: Path, conf: float | None = None, iou: float | None = None, threads: int = 0
    ):
        self.session = cpu_session(path, "detector model", threads)
        where = f"detector model {str(path)!r}"
        meta = session_metadata(self.session, DetectorModelMeta, where)
        self.meta = legacy_meta(self.session) if meta is None else meta
        check_input(self.session, self.meta, where)
        self.input_name = self.meta.input_name
        self.size_hw = self.meta.input_hw
        self.conf = self.meta.score_threshold if conf is None else conf
        self.iou = self.meta.iou_threshold if iou is None else iou

    @property
    def class_names(self) -> tuple[str, ...]:
        return self.meta.class_names

    def detect(self, frame: Frame) -> list[Detection]:
        meta = self.meta
        image, scale, (pad_u, pad_v) = letterbox(frame.image_bgr, self.size_hw, meta.letterbox_fill)
        pixels = image[:, :, ::-1] if meta.colour_order == "RGB" else image
        blob = np.ascontiguousarray(pixels.transpose(2, 0, 1), dtype=np.float32)[None]
        blob = (blob * np.float32(meta.pixel_scale) - _column(meta.mean)) / _column(meta.std)
        out = self.session.run(None, {self.input_name: blob})[0][0]  # (4 + classes, anchors)
        scores = out[4:].max(axis=0)
        classes = out[4:].argmax(axis=0)
        keep = scores >= self.conf
        if not keep.any():
            return []
        cx, cy, w, h = out[:4, keep]
        xyxy = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)
        kept_scores, kept_classes = scores[keep], classes[keep]
        # Across classes: one robot gives one box, of the model that scores it highest.
        picks = _nms_picks(xyxy, kept_scores, self.conf, self.iou)
        fw, fh = frame.size_wh
        detections = []
        for i in picks:
            u1, v1, u2, v2 = xyxy[i]
            box = Box(
                (u1 - pad_u) / scale,
                (v1 - pad_v) / scale,
                (u2 - pad_u) / scale,
                (v2 - pad_v) / scale,
            )
            clipped = box.clipped((fw, fh))
            if clipped is not None:
                detections.append(Detection(clipped, float(kept_scores[i]), int(kept_classes[i])))
        return sorted(detections, key=lambda d: -d.score)


def _nms_picks(xyxy: np.ndarray, scores: np.ndarray, conf: float, iou: float) -> np.ndarray:
    """The indexes non-maximum suppression keeps, best first."""
    xywh = np.stack([xyxy[:, 0], xyxy[:, 1], xyxy[:, 2] - xyxy[:, 0], xyxy[:, 3] - xyxy[:, 1]], 1)
    return np.array(cv2.dnn.NMSBoxes(xywh.tolist(), scores.tolist(), conf, iou), int).ravel()


def merged(detections: list[Detection], iou: float) -> list[Detection]:
    """Detections of several passes as one: non-maximum suppression over all, best first."""
    if not detections:
        return []
    xyxy = np.array([d.box.xyxy_px for d in detections], np.float64)
    scores = np.array([d.score for d in detections], np.float64)
    return [detections[i] for i in _nms_picks(xyxy, scores, 0.0, iou)]


class TwoScaleDetector(Detector):
    """The whole-frame search at its scale and at half of it, for robots nearer the camera
    than any the detector learned from.

    The detector learned the robot at the sizes the operator drew (give or take half, the
    scale augmentation): a robot twice as near as the nearest drawn one is twice as large
    and goes unseen. The half-scale pass shows it at a learned size. Only its boxes larger
    than the largest drawn robot are kept: the first pass sees smaller robots at a better
    scale. On ten real pictures, of the robots right in front of the camera that the first
    pass missed, it found 5 of 8 and 4 of 7 in two models, adding 0 and 3 false boxes
    (docs/results/footage.md).
    """

    def __init__(self, full: Detector, half: Detector, min_half_px: float, iou: float) -> None:
        self.full, self.half, self.min_half_px, self.iou = full, half, min_half_px, iou

    @property
    def class_names(self) -> tuple[str, ...]:
        return self.full.class_names

    def detect(self, frame: Frame) -> list[Detection]:
        large = [
            d
            for d in self.half.detect(frame)
            if max(d.box.width_px, d.box.height_px) > self.min_half_px
        ]
        found = self.full.detect(frame)
        return merged(found + large, self.iou) if large else found


def _column(values: tuple[float, float, float]) -> np.ndarray:
    """Per-channel values shaped to broadcast over an (N, 3, H, W) batch."""
    return np.asarray(values, np.float32).reshape(1, 3, 1, 1)


class RobotTracker:
    """Picks the robot's box: the best score, but where the robot can be while tracking.

    Another robot-like thing elsewhere in the picture must not steal the track, and the
    robot cannot jump: while it is unseen (hidden, or missed by the detector) the gate
    around its last box grows by `grow_sizes_per_s` of that box's diagonals a second, as
    far as it can have driven. Unseen for `forget_s`, anything goes: it may have been
    carried. In seconds, not frames, so it holds at any frame rate.
    """

    def __init__(
        self,
        gate_sizes: float = 1.5,
        min_gate_px: float = 40.0,
        grow_sizes_per_s: float = 2.0,
        forget_s: float = 5.0,
    ):
        self.gate_sizes, self.min_gate_px = gate_sizes, min_gate_px
        self.grow_sizes_per_s, self.forget_s = grow_sizes_per_s, forget_s
        self.last: Box | None = None
        self.last_t_s = -math.inf

    def gate_px(self, t_s: float) -> float | None:
        """How far from the last box's centre a box may be at t_s (None: anywhere)."""
        unseen_s = t_s - self.last_t_s
        if self.last is None or unseen_s > self.forget_s:
            return None
        sizes = self.gate_sizes + self.grow_sizes_per_s * max(0.0, unseen_s)
        return max(self.min_gate_px, sizes * math.hypot(self.last.width_px, self.last.height_px))

    def choose(self, detections: list[Detection], t_s: float) -> Detection | None:
        """The robot's box among a frame's detections (None: not seen), t_s its time."""
        candidates = detections
        gate = self.gate_px(t_s)
        if gate is not None:
            lu, lv = self.last.centre_px
            candidates = [
                d
                for d in detections
                if math.hypot(d.box.centre_px[0] - lu, d.box.centre_px[1] - lv) <= gate
            ]
        if not candidates:
            return None
        best = max(candidates, key=lambda d: d.score)
        self.last, self.last_t_s = best.box, t_s
        return best

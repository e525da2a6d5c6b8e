"""A box for every frame of a spin, from the operator's boxes on its first and last frame.

`linear` is the paper's: boxes interpolated edge by edge between the two drawn ones.
`motion` refines it with the fact that the camera stands still: the robot is the part of
the picture that differs from the same place seen while the robot was elsewhere (the
median of frames from the other spins). Each refined box must agree with the linear one
in position and size, or the linear box is kept; so an actor walking past, or a robot that
looks like the floor, degrades to the paper's method rather than to a wrong label.

Only frames that can be read get a box: a damaged frame (`Recording.unreadable`) is left
out of the labels, so the detector never trains on it.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np

from camservo.io.recording import Recording, UnreadableFrameError
from camservo.spin.schema import SpinAnnotation, SpinAnnotations
from camservo.types import Box

BACKGROUND_FRAMES = 25
ROI_GROW = 1.0  # the search region is the box grown by this many box sizes each side
MIN_DIFF = 18.0  # 8-bit levels: below this nothing counts as changed


def linear_boxes(spin: SpinAnnotation) -> dict[int, Box]:
    a = np.array(spin.first_box_xyxy_px)
    b = np.array(spin.last_box_xyxy_px)
    n = spin.last_frame - spin.first_frame
    return {spin.first_frame + k: Box.from_xyxy(a + (b - a) * (k / n)) for k in range(n + 1)}


def _roi(box: Box, size_wh: tuple[int, int]) -> tuple[int, int, int, int]:
    gw, gh = box.width_px * ROI_GROW, box.height_px * ROI_GROW
    w, h = size_wh
    return (
        max(0, int(box.u1 - gw)),
        max(0, int(box.v1 - gh)),
        min(w, int(np.ceil(box.u2 + gw))),
        min(h, int(np.ceil(box.v2 + gh))),
    )


def _background_indexes(n_frames: int, spin: SpinAnnotation, margin: int) -> np.ndarray:
    """Frames spread over the recording, away from this spin (the robot is elsewhere)."""
    candidates = np.array(
        [
            i
            for i in range(n_frames)
            if not spin.first_frame - margin <= i <= spin.last_frame + margin
        ]
    )
    if candidates.size == 0:
        return candidates
    picks = np.linspace(0, candidates.size - 1, min(BACKGROUND_FRAMES, candidates.size))
    return candidates[np.round(picks).astype(int)]


def _changed_box(
    crop: np.ndarray, background: np.ndarray, guess: Box, offset: tuple[int, int]
) -> Box | None:
    """The box of what differs from the background near the guess, in image pixels."""
    diff = np.abs(crop.astype(np.float32) - background).max(axis=2)
    # Lighting drifts between the background frames and this one: judge the change
    # against the spread of differences in the crop (mostly not robot).
    threshold = max(MIN_DIFF, float(np.median(diff)) * 4.0)
    mask = (diff > threshold).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    ox, oy = offset
    gx1, gy1 = guess.u1 - ox, guess.v1 - oy
    gx2, gy2 = guess.u2 - ox, guess.v2 - oy
    keep = []
    for label in range(1, n):
        x, y, w, h, area = stats[label]
        overlaps = x < gx2 and x + w > gx1 and y < gy2 and y + h > gy1
        if overlaps and area >= 0.02 * guess.area_px2:
            keep.append((x, y, x + w, y + h))
    if not keep:
        return None
    k = np.array(keep, dtype=float)
    return Box(k[:, 0].min() + ox, k[:, 1].min() + oy, k[:, 2].max() + ox, k[:, 3].max() + oy)


def _plausible(refined: Box, guess: Box) -> bool:
    ratio = refined.area_px2 / guess.area_px2
    du = abs(refined.centre_px[0] - guess.centre_px[0]) / guess.width_px
    dv = abs(refined.centre_px[1] - guess.centre_px[1]) / guess.height_px
    return 0.35 <= ratio <= 2.5 and du < 0.5 and dv < 0.5


def _background(
    rec: Recording, indexes: np.ndarray, roi: tuple[int, int, int, int]
) -> list[np.ndarray]:
    """The readable frames at indexes, cut to roi (x1, y1, x2, y2)."""
    x1, y1, x2, y2 = roi
    crops = []
    for i in indexes:
        try:
            crops.append(rec.frame(int(i)).image_bgr[y1:y2, x1:x2])
        except UnreadableFrameError:
            continue
    return crops


def motion_boxes(
    rec: Recording,
    spin: SpinAnnotation,
    frames: Iterable[tuple[int, np.ndarray]],
    size_wh: tuple[int, int],
) -> tuple[dict[int, Box], int]:
    """Refined boxes of the given frames of one spin, and how many kept the linear box."""
    linear = linear_boxes(spin)
    union = Box(
        min(b.u1 for b in linear.values()),
        min(b.v1 for b in linear.values()),
        max(b.u2 for b in linear.values()),
        max(b.v2 for b in linear.values()),
    )
    x1, y1, x2, y2 = _roi(union, size_wh)
    stack = _background(rec, _background_indexes(len(rec), spin, margin=30), (x1, y1, x2, y2))
    background = np.median(np.stack(stack), axis=0).astype(np.float32) if len(stack) >= 3 else None
    out: dict[int, Box] = {}
    fallbacks = 0
    for index, image in frames:
        guess = linear[index]
        refined = None
        if background is not None:
            refined = _changed_box(image[y1:y2, x1:x2], background, guess, (x1, y1))
        if refined is not None and _plausible(refined, guess):
            out[index] = refined
        else:
            out[index] = guess
            fallbacks += 1
    return out, fallbacks


def interpolate_spins(
    rec: Recording, annotations: SpinAnnotations, method: str
) -> tuple[dict[int, tuple[int, Box]], int]:
    """{frame: (spin, box)} for every readable frame of every spin, and the count of
    fallbacks; the unreadable frames are left in rec.unreadable."""
    boxes: dict[int, tuple[int, Box]] = {}
    fallbacks = 0
    for k, spin in enumerate(annotations.spins):
        frames = (
            (f.index, f.image_bgr) for f in rec.iter_frames(spin.first_frame, spin.last_frame)
        )
        if method == "linear":
            linear = linear_boxes(spin)
            spin_boxes = {i: linear[i] for i, _ in frames}
        else:
            spin_boxes, n_fallback = motion_boxes(rec, spin, frames, annotations.image_wh)
            fallbacks += n_fallback
        boxes.update({i: (k, b) for i, b in spin_boxes.items()})
    return boxes, fallbacks

"""A box for every frame of a spin, from the operator's boxes on its first and last frame.

`linear` is the paper's: boxes interpolated edge by edge between the two drawn ones (and
through any drawn between them).
`motion` refines it with the fact that the camera stands still: the robot is the part of
the picture that differs from the same place seen while the robot was elsewhere (the
median of frames from the other spins). It assumes nothing about where in its body the
robot turns: the turning point is where the picture changed in most of the spin's frames
(`_spin_core`), and a refined box is the changed part touching it. A refined box must be
of the drawn box's size, hold the turning point and agree with its neighbours in time,
and, for a robot whose refined boxes nearly all overlap the linear ones (it turns about
its box's middle), overlap the linear box too. A frame without one takes the box bridged
from the refined ones either side, over up to an eighth of a turn, and else the linear
box. So an actor walking past, or a robot that looks like the floor, degrades to the
paper's method rather than to a wrong label.

Only frames that can be read get a box: a damaged frame (`Recording.unreadable`) is left
out of the labels, so the detector never trains on it.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from camservo.io.recording import Recording, UnreadableFrameError
from camservo.spin.schema import SpinAnnotation, SpinAnnotations
from camservo.types import Box

BACKGROUND_FRAMES = 25
ROI_GROW = 1.0  # the search region: the box grown by this many of its long sides each side
MIN_DIFF = 18.0  # 8-bit levels: below this nothing counts as changed
CORE_SHARE = 0.5  # changed in this share of a spin's frames: where the robot always is
MIN_CORE_SHARE = 0.02  # of the drawn box's area: a smaller core is too little to go by
MIN_PART_SHARE = 0.02  # of the drawn box's area: smaller changed parts are noise
MIN_NEIGHBOUR_IOU = 0.6  # a refined box agrees this well with a frame next to it
# A spin whose refined boxes overlap the linear ones (IoU MIN_LINE_IOU) in this share of
# its frames is of a robot turning about the middle of its box.
ABOUT_ITS_MIDDLE, MIN_LINE_IOU = 0.95, 0.5


def linear_boxes(spin: SpinAnnotation) -> dict[int, Box]:
    """Boxes interpolated edge by edge between the drawn ones, for every frame of the spin."""
    drawn = spin.drawn()
    out: dict[int, Box] = {}
    for (f0, b0), (f1, b1) in itertools.pairwise(drawn):
        a, b = np.array(b0), np.array(b1)
        out.update({f0 + k: Box.from_xyxy(a + (b - a) * (k / (f1 - f0))) for k in range(f1 - f0)})
    out[spin.last_frame] = Box.from_xyxy(spin.last_box_xyxy_px)
    return out


def _roi(box: Box, size_wh: tuple[int, int]) -> tuple[int, int, int, int]:
    # A turning robot reaches as far as its longest side in every direction: a long robot
    # seen end-on has a narrow box that is wide a quarter turn later.
    gw = gh = max(box.width_px, box.height_px) * ROI_GROW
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


def _changed_mask(crop: np.ndarray, background: np.ndarray) -> np.ndarray:
    """What differs from the background: a 0/1 mask of the crop."""
    diff = np.abs(crop.astype(np.float32) - background).max(axis=2)
    # Lighting drifts between the background frames and this one: judge the change
    # against the spread of differences in the crop (mostly not robot).
    threshold = max(MIN_DIFF, float(np.median(diff)) * 4.0)
    mask = (diff > threshold).astype(np.uint8)
    # A part only a little unlike the floor (a light body on a light carpet) is lost in
    # each pixel's noise, not in the mean of a few: 5 x 5 means against their own spread.
    # The strong pixels and the ring their means would smear over the floor are left out
    # of those means, so the erosion that undoes the smear need only be 1 px: a 5 x 5 one
    # wiped out weak parts thinner than 5 px (the minibot's light skirt).
    near_strong = cv2.dilate(mask, np.ones((5, 5), np.uint8)).astype(bool)
    smooth = cv2.blur(np.where(near_strong, float(np.median(diff)), diff), (5, 5))
    level = float(np.median(smooth))
    spread = 1.4826 * float(np.median(np.abs(smooth - level)))
    weak = (smooth > level + 5.0 * max(spread, 1.0)) & (diff > level)
    weak = cv2.erode(weak.astype(np.uint8), np.ones((3, 3), np.uint8))
    # Specks are left to the parts' size test (_box_touching): an opening here would also
    # cut a thin mast off the robot.
    return cv2.morphologyEx(mask | weak, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))


def _box_touching(mask: np.ndarray, core: np.ndarray, min_area_px: float) -> Box | None:
    """The box of the changed parts that touch the core, in the mask's pixels."""
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    touching = [k for k in np.unique(labels[core]) if k > 0]
    keep = [stats[k] for k in touching if stats[k, cv2.CC_STAT_AREA] >= min_area_px]
    if not keep:
        return None
    k = np.array(keep, dtype=float)
    return Box(k[:, 0].min(), k[:, 1].min(), (k[:, 0] + k[:, 2]).max(), (k[:, 1] + k[:, 3]).max())


def _spin_core(masks: list[np.ndarray], drawn: Box) -> tuple[np.ndarray, tuple[float, float]]:
    """Where the robot is in most frames of its spin, and that place's centre.

    A robot turning on the spot covers the ground around its turning point all the time,
    wherever that point is in its body; so the pixels that changed in most frames,
    inside the drawn box, are about that point. A thing moved between spins changes
    every frame too, hence the drawn box. With too few such pixels (a robot much like
    the floor) the drawn box is the core.
    """
    inside = np.zeros(masks[0].shape, bool)
    inside[int(drawn.v1) : int(np.ceil(drawn.v2)), int(drawn.u1) : int(np.ceil(drawn.u2))] = True
    core = (np.mean(masks, axis=0) >= CORE_SHARE) & inside
    if core.sum() < MIN_CORE_SHARE * drawn.area_px2:
        core = inside
    rows, cols = np.nonzero(core)
    return core, (float(cols.mean()), float(rows.mean()))


def _plausible(refined: Box, drawn_px2: float, centre: tuple[float, float]) -> bool:
    """Of the drawn boxes' size, and over the turning point (in every robot's footprint)."""
    ratio = refined.area_px2 / drawn_px2
    u, v = centre
    return 0.35 <= ratio <= 2.5 and refined.u1 <= u <= refined.u2 and refined.v1 <= v <= refined.v2


def _refined(
    masks: list[np.ndarray], core: np.ndarray, area_px2: float, centre: tuple[float, float]
) -> list[Box | None]:
    """Each frame's box of the changed parts touching the core, where it is plausible."""
    out: list[Box | None] = []
    for mask in masks:
        box = _box_touching(mask, core, MIN_PART_SHARE * area_px2)
        out.append(box if box is not None and _plausible(box, area_px2, centre) else None)
    return out


def _near_the_line_if_it_turns_about_its_middle(
    boxes: list[Box | None], linear: list[Box]
) -> list[Box | None]:
    """Where nearly every refined box overlaps the linear one, the robot turns about the
    middle of its box and the straight line is a good guess: a refined box far off it
    is a passer-by or a change in the background, not the robot, and is dropped."""
    overlaps = [b.iou(line) >= MIN_LINE_IOU for b, line in zip(boxes, linear, strict=True) if b]
    if not overlaps or np.mean(overlaps) < ABOUT_ITS_MIDDLE:
        return boxes
    return [
        b if b is None or b.iou(line) >= MIN_LINE_IOU else None
        for b, line in zip(boxes, linear, strict=True)
    ]


def _steady(boxes: list[Box | None]) -> list[Box | None]:
    """The boxes that agree with the box of a frame next to them (a passer-by's or a
    noise blob's single frames do not)."""

    def agrees(box: Box, k: int) -> bool:
        near = [boxes[j] for j in (k - 1, k + 1) if 0 <= j < len(boxes)]
        return len(boxes) == 1 or any(
            b is not None and box.iou(b) >= MIN_NEIGHBOUR_IOU for b in near
        )

    return [None if b is None or not agrees(b, k) else b for k, b in enumerate(boxes)]


def _widest_gap_middle(indexes: list[int], found: list[bool]) -> int | None:
    """The middle frame of the longest run of frames not found."""
    best, start = (0, None), None
    for k, ok in enumerate([*found, True]):
        if not ok and start is None:
            start = k
        elif ok and start is not None:
            best = max(best, (k - start, indexes[(start + k - 1) // 2]), key=lambda b: b[0])
            start = None
    return best[1]


def _bridged(boxes: list[Box | None], linear: list[Box], max_gap: int) -> tuple[list[Box], int]:
    """Each missing box from the boxes either side, edge by edge, across a gap of up to
    max_gap frames; else the linear box. The boxes, and how many are linear."""
    known = [k for k, b in enumerate(boxes) if b is not None]
    out, kept_linear = [], 0
    for k, box in enumerate(boxes):
        if box is not None:
            out.append(box)
            continue
        i = bisect.bisect(known, k)
        before, after = (known[i - 1] if i > 0 else None), (known[i] if i < len(known) else None)
        if before is not None and after is not None and after - before <= max_gap:
            a, b = np.array(boxes[before].xyxy_px), np.array(boxes[after].xyxy_px)
            out.append(Box.from_xyxy(a + (b - a) * (k - before) / (after - before)))
        else:
            out.append(linear[k])
            kept_linear += 1
    return out, kept_linear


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


@dataclass(frozen=True)
class SpinLabelCounts:
    """How a spin's frames got their boxes: their own, bridged from neighbours, linear."""

    refined: int
    bridged: int
    linear: int
    # The middle frame of the longest run of frames without a box of their own: where
    # one more drawn box helps most (None: every frame found the robot).
    widest_gap_frame: int | None = None

    @property
    def frames(self) -> int:
        return self.refined + self.bridged + self.linear

    @property
    def fallbacks(self) -> int:
        return self.bridged + self.linear


def motion_boxes(
    rec: Recording,
    spin: SpinAnnotation,
    frames: Iterable[tuple[int, np.ndarray]],
    size_wh: tuple[int, int],
    turns: int = 1,
) -> tuple[dict[int, Box], SpinLabelCounts]:
    """Refined boxes of the given frames of one spin, and how each frame got its box."""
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
    indexes, masks = [], []
    for index, image in frames:  # one frame at a time: only the masks are kept
        indexes.append(index)
        if background is not None:
            masks.append(_changed_mask(image[y1:y2, x1:x2], background))
    if background is None or not indexes:
        gap_frame = _widest_gap_middle(indexes, [False] * len(indexes))
        return {i: linear[i] for i in indexes}, SpinLabelCounts(0, 0, len(indexes), gap_frame)
    # The linear boxes run between the drawn ones: their union is the drawn boxes' too.
    region = Box(union.u1 - x1, union.v1 - y1, union.u2 - x1, union.v2 - y1)
    area_px2 = float(np.median([Box.from_xyxy(b).area_px2 for _, b in spin.drawn()]))
    core, centre = _spin_core(masks, region)
    kept = _steady(_refined(masks, core, area_px2, centre))
    kept = [None if b is None else Box(b.u1 + x1, b.v1 + y1, b.u2 + x1, b.v2 + y1) for b in kept]
    kept = _near_the_line_if_it_turns_about_its_middle(kept, [linear[i] for i in indexes])
    own = sum(b is not None for b in kept)
    gap_frame = _widest_gap_middle(indexes, [b is not None for b in kept])
    # Where no box of its own was found, a drawn box stands for its frame.
    drawn_at = {f: Box.from_xyxy(b) for f, b in spin.drawn()}
    kept = [drawn_at.get(i) if b is None else b for i, b in zip(indexes, kept, strict=True)]
    # A gap of up to an eighth of a turn is bridged between the boxes either side.
    max_gap = max(1, round((spin.last_frame - spin.first_frame) / (8 * turns)))
    boxes, kept_linear = _bridged(kept, [linear[i] for i in indexes], max_gap)
    bridged = len(boxes) - own - kept_linear
    counts = SpinLabelCounts(own, bridged, kept_linear, gap_frame)
    return dict(zip(indexes, boxes, strict=True)), counts


def interpolate_spins(
    rec: Recording, annotations: SpinAnnotations, method: str, turns: int = 1
) -> tuple[dict[int, tuple[int, Box]], list[SpinLabelCounts]]:
    """{frame: (spin, box)} for every readable frame of every spin, and per spin how its
    frames got their boxes; the unreadable frames are left in rec.unreadable."""
    boxes: dict[int, tuple[int, Box]] = {}
    counts: list[SpinLabelCounts] = []
    for k, spin in enumerate(annotations.spins):
        frames = (
            (f.index, f.image_bgr) for f in rec.iter_frames(spin.first_frame, spin.last_frame)
        )
        if method == "linear":
            linear = linear_boxes(spin)
            spin_boxes = {i: linear[i] for i, _ in frames}
            counts.append(SpinLabelCounts(0, 0, len(spin_boxes)))
        else:
            spin_boxes, spin_counts = motion_boxes(rec, spin, frames, annotations.image_wh, turns)
            counts.append(spin_counts)
        boxes.update({i: (k, b) for i, b in spin_boxes.items()})
    return boxes, counts

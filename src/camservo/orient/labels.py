"""Heading labels that cost no human effort: the vector between two detected boxes.

Frame i is labelled with the image heading of the vector from its box centre to that of
a later frame j (DESIGN.md section 2). The partner j is the first frame from interval_s
to max_interval_s (three intervals) later whose box moved at least min_move_box box
sizes (the square root of the box's area) and at least min_move_px, where both frames
have a detection and the robot did not turn on the spot in between (a turn moves the
box little and in no useful direction).

The threshold is in box sizes because the detector's centre error grows with the box:
a fixed number of pixels is a loose check on a near robot and unreachable for a small
or far one. The partner may be later than interval_s because a robot that drives away
from or toward the camera moves its box slowly; waiting longer labels those headings too
rather than leaving the depth direction without labels.

Optionally the box must also keep its size over the interval. A box that grows or shrinks
by more than a few per cent in a second of straight driving is one that something passed
in front of, or that took in a neighbouring object; its centre then moves for reasons
other than the robot's heading (the workshop's passer-by, benchmarks/orient_labels.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camservo.angles import TWO_PI
from camservo.orient.config import OrientLabelConfig

SECTOR_DEG = 30
N_SECTORS = 360 // SECTOR_DEG
BANDS = ("far", "middle", "near")  # thirds of the detected frames by apparent size


def apparent_size_px(boxes_xyxy_px: np.ndarray) -> np.ndarray:
    """(N,) the square root of each box's area, NaN where there is no box."""
    boxes = np.asarray(boxes_xyxy_px, dtype=float)
    return np.sqrt(np.prod(boxes[:, 2:] - boxes[:, :2], axis=1))


def box_track_labels(
    times_s: np.ndarray,
    boxes_xyxy_px: np.ndarray,
    turning: np.ndarray,
    cfg: OrientLabelConfig,
) -> np.ndarray:
    """phi in [0, 2 pi) per frame, NaN where there is no label.

    times_s: (N,) increasing. boxes_xyxy_px: (N, 4), NaN where no detection.
    turning: (N,) True for frames in a turn (commanded angular speed, not zero speed).
    """
    times_s = np.asarray(times_s, dtype=float)
    boxes = np.asarray(boxes_xyxy_px, dtype=float)
    turning = np.asarray(turning, dtype=bool)
    n = len(times_s)
    if boxes.shape != (n, 4) or turning.shape != (n,):
        raise ValueError(
            f"box_track_labels needs boxes_xyxy_px ({n}, 4) and turning ({n},), "
            f"got {boxes.shape} and {turning.shape}"
        )
    phi = np.full(n, np.nan)
    if n == 0:
        return phi
    centres = (boxes[:, :2] + boxes[:, 2:]) / 2
    sizes = boxes[:, 2:] - boxes[:, :2]
    need_px = np.maximum(cfg.min_move_px, cfg.min_move_box * apparent_size_px(boxes))
    first = np.searchsorted(times_s, times_s + cfg.interval_s - 1e-9, side="left")
    last = np.searchsorted(times_s, times_s + cfg.longest_interval_s + 1e-9, side="right") - 1
    last = np.minimum(np.maximum(last, first), n - 1)
    # Turning frames counted up to each index: a turn between i and j shows as a difference.
    turns_before = np.concatenate([[0], np.cumsum(turning)])
    for i in np.flatnonzero((first < n) & np.isfinite(need_px)):
        j = _partner(i, first[i], last[i], centres, need_px[i], turns_before)
        if j is None:
            continue
        if cfg.max_size_ratio is not None and _size_ratio(sizes[i : j + 1]) > cfg.max_size_ratio:
            continue
        d = centres[j] - centres[i]
        phi[i] = np.remainder(np.arctan2(-d[1], d[0]), TWO_PI)
    return phi


def _partner(i, first, last, centres, need_px, turns_before) -> int | None:
    """The first frame in first..last that moved need_px from frame i with no turn between."""
    for j in range(first, last + 1):
        if turns_before[j + 1] - turns_before[i] > 0:
            return None  # a turn now spoils every later partner too
        d = centres[j] - centres[i]
        if np.isfinite(d).all() and np.hypot(d[0], d[1]) >= need_px:
            return j
    return None


def _size_ratio(sizes_px: np.ndarray) -> float:
    """Largest over smallest width or height among the detected frames of a stretch."""
    seen = sizes_px[np.isfinite(sizes_px).all(axis=1)]
    return float(np.max(seen.max(axis=0) / np.maximum(seen.min(axis=0), 1e-9)))


def sector_of(phi_rad: np.ndarray) -> np.ndarray:
    """The 30-degree sector (0 .. N_SECTORS - 1) of each finite heading."""
    return (np.degrees(np.asarray(phi_rad, float)) // SECTOR_DEG).astype(int) % N_SECTORS


def sector_weights(phi_rad: np.ndarray, floor_share: float = 0.2) -> np.ndarray:
    """Per-label weights, mean 1, that give each 30-degree sector the same total weight.

    A sector with fewer labels than floor_share of an even share counts as having that
    many, so that a handful of labels is not drawn dozens of times an epoch.
    """
    k = sector_of(phi_rad)
    counts = np.bincount(k, minlength=N_SECTORS)
    w = 1.0 / np.maximum(counts[k], floor_share * len(k) / N_SECTORS)
    return w * len(k) / max(w.sum(), 1e-12)


@dataclass(frozen=True)
class LabelCoverage:
    """Where the labels are: per 30-degree sector of image heading, and per distance band.

    The bands are thirds of the detected frames by apparent size (the square root of the
    box's area): with an uncalibrated camera the box's size is what tells far from near.
    """

    per_sector: list[int]  # sector k holds headings in [30 k, 30 (k + 1)) degrees
    band_detected: dict[str, int]
    band_labelled: dict[str, int]

    @property
    def fewest(self) -> tuple[int, int]:
        """(count, start of the sector in degrees) of the sector with the fewest labels."""
        k = int(np.argmin(self.per_sector))
        return self.per_sector[k], k * SECTOR_DEG

    def figures(self) -> dict:
        return {
            "labels_per_sector": self.per_sector,
            "min_labels_per_sector": self.fewest[0],
            "band_detected": self.band_detected,
            "band_labelled": self.band_labelled,
        }

    def summary(self) -> str:
        count, start = self.fewest
        shares = "/".join(
            f"{self.band_labelled[b] / max(1, self.band_detected[b]):.0%}" for b in BANDS
        )
        return (
            f"{count} labels in the emptiest 30-degree sector ({start}-{start + SECTOR_DEG}), "
            f"{max(self.per_sector)} in the fullest; far/middle/near frames labelled {shares}"
        )


def label_coverage(phi_rad: np.ndarray, boxes_xyxy_px: np.ndarray) -> LabelCoverage:
    phi_rad = np.asarray(phi_rad, dtype=float)
    labelled = np.isfinite(phi_rad)
    per_sector = np.bincount(sector_of(phi_rad[labelled]), minlength=N_SECTORS).tolist()
    size = apparent_size_px(boxes_xyxy_px)
    seen = np.isfinite(size)
    if seen.any():
        edges = np.quantile(size[seen], [1 / 3, 2 / 3])
        band = np.searchsorted(edges, size, side="right")
    else:
        band = np.zeros(len(size), int)
    detected = {b: int(np.sum(seen & (band == k))) for k, b in enumerate(BANDS)}
    with_label = {b: int(np.sum(labelled & seen & (band == k))) for k, b in enumerate(BANDS)}
    return LabelCoverage(per_sector, detected, with_label)

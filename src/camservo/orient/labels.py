"""Heading labels that cost no human effort: the vector between two detected boxes.

For frame i and the first frame j at least interval_s later, the image heading of the
vector from the box centre in i to the one in j labels frame i (DESIGN.md section 2),
provided both frames have a detection, the robot moved at least min_move_px between
them, and it was not turning on the spot anywhere in between (a turn moves the box
little and in no useful direction).

Optionally the box must also keep its size over the interval. A box that grows or shrinks
by more than a few per cent in a second of straight driving is one that something passed
in front of, or that took in a neighbouring object; its centre then moves for reasons
other than the robot's heading (the workshop's passer-by, benchmarks/orient_labels.py).
"""

from __future__ import annotations

import numpy as np

from camservo.angles import TWO_PI


def box_track_labels(
    times_s: np.ndarray,
    centres_px: np.ndarray,
    turning: np.ndarray,
    interval_s: float,
    min_move_px: float,
    sizes_px: np.ndarray | None = None,
    max_size_ratio: float | None = None,
) -> np.ndarray:
    """phi in [0, 2 pi) per frame, NaN where there is no label.

    times_s: (N,) increasing. centres_px: (N, 2) box centres, NaN where no detection.
    turning: (N,) True for frames in a turn (commanded angular speed, not zero speed).
    sizes_px: (N, 2) box widths and heights; with max_size_ratio, a frame gets no label
    where the largest width (or height) among the detections from it to its partner
    exceeds the smallest by more than that ratio.
    """
    times_s = np.asarray(times_s, dtype=float)
    centres_px = np.asarray(centres_px, dtype=float)
    turning = np.asarray(turning, dtype=bool)
    n = len(times_s)
    if centres_px.shape != (n, 2) or turning.shape != (n,):
        raise ValueError(
            f"box_track_labels needs centres_px ({n}, 2) and turning ({n},), "
            f"got {centres_px.shape} and {turning.shape}"
        )
    if max_size_ratio is not None and (sizes_px is None or np.shape(sizes_px) != (n, 2)):
        raise ValueError(
            f"box_track_labels with max_size_ratio needs sizes_px ({n}, 2), "
            f"got {None if sizes_px is None else np.shape(sizes_px)}"
        )
    phi = np.full(n, np.nan)
    if n == 0:
        return phi
    later = np.searchsorted(times_s, times_s + interval_s - 1e-9, side="left")
    # Turning frames counted up to each index: a turn between i and j shows as a difference.
    turns_before = np.concatenate([[0], np.cumsum(turning)])
    for i in np.flatnonzero(later < n):
        j = later[i]
        if turns_before[j + 1] - turns_before[i] > 0:
            continue
        d = centres_px[j] - centres_px[i]
        if not np.isfinite(d).all() or np.hypot(d[0], d[1]) < min_move_px:
            continue
        if max_size_ratio is not None and _size_ratio(sizes_px[i : j + 1]) > max_size_ratio:
            continue
        phi[i] = np.remainder(np.arctan2(-d[1], d[0]), TWO_PI)
    return phi


def _size_ratio(sizes_px: np.ndarray) -> float:
    """Largest over smallest width or height among the detected frames of a stretch."""
    seen = sizes_px[np.isfinite(sizes_px).all(axis=1)]
    return float(np.max(seen.max(axis=0) / np.maximum(seen.min(axis=0), 1e-9)))

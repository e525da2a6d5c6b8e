"""The paper's splits of a wander recording, by time (never shuffled frame by frame)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camservo.errors import CamservoError


@dataclass(frozen=True)
class Splits:
    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def time_splits(
    times_s: np.ndarray, test_minutes: float, val_share: float, scarce_minutes: float | None = None
) -> Splits:
    """Indexes into times_s: the last test_minutes are test; of the rest (or of its first
    scarce_minutes), the last val_share is validation and the remainder trains."""
    times_s = np.asarray(times_s, dtype=float)
    if times_s.size == 0:
        raise CamservoError("no labelled frames to split")
    order = np.argsort(times_s, kind="stable")
    t = times_s[order]
    test_from = t[-1] - test_minutes * 60.0
    test = order[t > test_from] if test_minutes > 0 else order[:0]
    rest = order[t <= test_from] if test_minutes > 0 else order
    if scarce_minutes is not None:
        rest = rest[times_s[rest] < t[0] + scarce_minutes * 60.0]
    n_val = round(len(rest) * val_share)
    if len(rest) - n_val < 1:
        raise CamservoError(
            f"only {len(rest)} labelled frames before the test minutes: nothing left to train on"
        )
    return Splits(train=rest[: len(rest) - n_val], val=rest[len(rest) - n_val :], test=test)

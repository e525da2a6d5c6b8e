"""Robots keep apart in the picture by a strict priority (camservo.fleet.config's
SeparationConfig says the rule and why it cannot deadlock)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from camservo.fleet.config import SeparationConfig
from camservo.geometry import box_size_px
from camservo.types import Box, Twist


@dataclass(frozen=True)
class Give:
    """What separation asks of one robot now: None (go on), "yield" (stand) or "back"
    (back away), with the robot it gives way to."""

    action: str | None = None
    to: str | None = None


def apart_sizes(a: Box, b: Box) -> float:
    """The distance between two boxes' centres, in the pair's mean robot size."""
    (au, av), (bu, bv) = a.centre_px, b.centre_px
    size = max(1.0, (box_size_px(a) + box_size_px(b)) / 2.0)
    return math.hypot(au - bu, av - bv) / size


def give_way(
    boxes: dict[str, Box],
    ranked: list[str],
    cfg: SeparationConfig,
    wanderers: frozenset[str] = frozenset(),
) -> dict[str, Give]:
    """Per robot seen (boxes, by name), what it must do for the robots above it.

    ranked: every robot, highest priority first. A robot above another that must back
    away from it stands too while the other backs. Between two of the wanderers the
    distances are the wanderers'."""
    out = {name: Give() for name in boxes}
    for i, low in enumerate(ranked):
        if low not in boxes:
            continue
        for high in ranked[:i]:
            if high not in boxes:
                continue
            apart = apart_sizes(boxes[low], boxes[high])
            yield_sizes, stop_sizes = cfg.sizes(low in wanderers and high in wanderers)
            if apart < stop_sizes:
                out[low] = Give("back", high)
                if out[high].action is None:
                    out[high] = Give("yield", low)
                break
            if apart < yield_sizes and out[low].action is None:
                out[low] = Give("yield", high)
    return out


def backing(cfg: SeparationConfig) -> Twist:
    return Twist(-cfg.back_v_mps, 0.0)

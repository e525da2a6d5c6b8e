"""Angle helpers, following DESIGN.md section 2.

Image headings live in [0, 2*pi), counter-clockwise on screen from +u (v points down,
so "up the screen" is pi/2). Differences live in (-pi, pi]. Degrees only at the edges.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

TWO_PI = 2.0 * math.pi


def wrap_2pi(angle_rad: ArrayLike) -> np.ndarray | float:
    """Wrap an angle (or array of angles) to [0, 2*pi)."""
    wrapped = np.mod(np.asarray(angle_rad, dtype=float), TWO_PI)
    # np.mod can return exactly 2*pi for tiny negative inputs (-1e-17 % 2pi == 2pi).
    wrapped = np.where(wrapped >= TWO_PI, 0.0, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def wrap_pi(angle_rad: ArrayLike) -> np.ndarray | float:
    """Wrap an angle (or array of angles) to (-pi, pi]."""
    a = np.asarray(angle_rad, dtype=float)
    wrapped = math.pi - np.mod(math.pi - a, TWO_PI)
    # Same float edge as above, mirrored: the result must never be exactly -pi.
    wrapped = np.where(wrapped <= -math.pi, math.pi, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def angle_diff(a_rad: ArrayLike, b_rad: ArrayLike) -> np.ndarray | float:
    """The signed difference a - b wrapped to (-pi, pi]: how far to turn from b to reach a."""
    return wrap_pi(np.asarray(a_rad, dtype=float) - np.asarray(b_rad, dtype=float))


def circular_mean(angles_rad: ArrayLike, weights: ArrayLike | None = None) -> tuple[float, float]:
    """Weighted circular mean in [0, 2*pi) and the mean resultant length in [0, 1].

    The resultant length is 1 when all angles agree and near 0 when they cancel out;
    when it is exactly 0 the mean is undefined and 0.0 is returned.
    """
    a = np.asarray(angles_rad, dtype=float).ravel()
    if a.size == 0:
        raise ValueError("circular_mean of no angles")
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.shape != a.shape:
        raise ValueError(f"weights shape {w.shape} does not match angles shape {a.shape}")
    total = float(w.sum())
    if total <= 0:
        raise ValueError("circular_mean weights must sum to a positive number")
    s = float(np.sum(w * np.sin(a))) / total
    c = float(np.sum(w * np.cos(a))) / total
    length = math.hypot(s, c)
    mean = 0.0 if length < 1e-12 else float(wrap_2pi(math.atan2(s, c)))
    return mean, min(length, 1.0)


def image_heading(u1: float, v1: float, u2: float, v2: float) -> float:
    """Heading in [0, 2*pi) of the image vector from (u1, v1) to (u2, v2).

    v points down the image, so the vertical component is negated: moving right is 0,
    moving up the screen is pi/2.
    """
    return float(wrap_2pi(math.atan2(-(v2 - v1), u2 - u1)))


def to_deg(angle_rad: ArrayLike) -> np.ndarray | float:
    """Radians to degrees, for output at the edges (CLI, reports)."""
    d = np.degrees(np.asarray(angle_rad, dtype=float))
    return float(d) if d.ndim == 0 else d


def from_deg(angle_deg: ArrayLike) -> np.ndarray | float:
    """Degrees (from a user or a config file) to radians."""
    r = np.radians(np.asarray(angle_deg, dtype=float))
    return float(r) if r.ndim == 0 else r

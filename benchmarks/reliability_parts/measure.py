"""The soak's measures, as plain functions of the times recorded (tested on their own).

Times are seconds on the machine's monotonic clock, which every process here shares.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

Interval = tuple[float, float]
Point = tuple[float, float]


def zero_time(
    commands: np.ndarray, t_inject_s: float, t_until_s: float, robot_timeout_s: float
) -> tuple[float | None, str | None]:
    """When the robot's command became zero after t_inject_s: (time, how), or (None,
    None) if it did not by t_until_s.

    commands: (N, 3) arrival time, v_mps, omega_radps as they reached the robot. The
    robot holds each command until the next; with none for robot_timeout_s it stops by
    itself (sim serve's and the robot agent's own stop). how: 'command' when a zero
    command arrived, 'robot_timeout' when the robot's own stop came first, 'before' when
    the robot was not moving when the fault began."""
    t, moving = commands[:, 0], (commands[:, 1] != 0) | (commands[:, 2] != 0)
    before = np.flatnonzero(t <= t_inject_s)
    if before.size == 0 or not moving[before[-1]]:
        return t_inject_s, "before"
    prev = t[before[-1]]
    if t_inject_s - prev > robot_timeout_s:
        return t_inject_s, "before"
    for i in np.flatnonzero((t > t_inject_s) & (t <= t_until_s)):
        if t[i] - prev > robot_timeout_s:
            return prev + robot_timeout_s, "robot_timeout"
        if not moving[i]:
            return float(t[i]), "command"
        prev = t[i]
    if t_until_s - prev > robot_timeout_s:
        return prev + robot_timeout_s, "robot_timeout"
    return None, None


def moved_after(commands: np.ndarray, t_from_s: float, t_until_s: float) -> bool:
    """Whether a command that drives arrived in (t_from_s, t_until_s]."""
    t = commands[:, 0]
    sel = (t > t_from_s) & (t <= t_until_s)
    return bool(np.any((commands[sel, 1] != 0) | (commands[sel, 2] != 0)))


def standstill_time(
    truth: np.ndarray, t_from_s: float, speed_mps: float = 0.01, turn_radps: float = 0.05
) -> float | None:
    """The first arrival time after t_from_s from which the true robot moved less than
    speed_mps and turned less than turn_radps over the next two truth intervals, or None.

    truth: (N, 4) arrival time, x_m, y_m, yaw_rad."""
    rows = truth[truth[:, 0] >= t_from_s]
    if len(rows) < 3:
        return None
    dt = np.diff(rows[:, 0])
    dt[dt <= 0] = np.inf
    speed = np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2])) / dt
    dyaw = np.angle(np.exp(1j * np.diff(rows[:, 3])))
    still = (speed < speed_mps) & (np.abs(dyaw) / dt < turn_radps)
    for i in range(len(still) - 1):
        if still[i] and still[i + 1]:
            return float(rows[i, 0])
    return None


def true_motion(truth: np.ndarray, t_from_s: float, t_until_s: float) -> tuple[float, float]:
    """How far the true robot got from where it was at t_from_s by t_until_s, and how far
    it turned from its heading then: (metres, radians)."""
    rows = truth[(truth[:, 0] >= t_from_s) & (truth[:, 0] <= t_until_s)]
    if len(rows) < 2:
        return 0.0, 0.0
    dist = np.hypot(rows[:, 1] - rows[0, 1], rows[:, 2] - rows[0, 2])
    turn = np.abs(np.angle(np.exp(1j * (rows[:, 3] - rows[0, 3]))))
    return float(dist.max()), float(turn.max())


def _overlap_s(a: float, b: float, spans: Sequence[Interval]) -> float:
    return sum(max(0.0, min(b, e) - max(a, s)) for s, e in spans)


def silences(times_s: Sequence[float], t_start_s: float, t_end_s: float, gap_s: float) -> list:
    """The stretches of [t_start_s, t_end_s] longer than gap_s with no time in times_s."""
    edges = [t_start_s, *sorted(t for t in times_s if t_start_s < t < t_end_s), t_end_s]
    return [(a, b) for a, b in itertools.pairwise(edges) if b - a > gap_s]


def recording_loss_s(
    stamps_s: Sequence[float],
    t_start_s: float,
    t_end_s: float,
    excused: Sequence[Interval],
    tolerance_s: float,
) -> float:
    """Seconds of a run that its recording does not cover and should have.

    Each gap between consecutive recorded frames (the run's start and end count as
    frames) loses its length beyond tolerance_s, less the parts of it excused: when the
    camera gave the page no frame, or the loop was held by the injected perception stall.
    """
    edges = [t_start_s, *sorted(t for t in stamps_s if t_start_s <= t <= t_end_s), t_end_s]
    lost = 0.0
    for a, b in itertools.pairwise(edges):
        lost += max(0.0, (b - a) - _overlap_s(a, b, excused) - tolerance_s)
    return lost


def percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else None


def inside(point: Point, polygon: Sequence[Point]) -> bool:
    """Whether point lies inside the polygon (ray casting; on an edge counts either way)."""
    u, v = point
    hit = False
    for (u1, v1), (u2, v2) in zip(polygon, [*polygon[1:], polygon[0]], strict=False):
        if (v1 > v) != (v2 > v) and u < u1 + (v - v1) * (u2 - u1) / (v2 - v1):
            hit = not hit
    return hit


def out_and_back(
    start_px: Point,
    phi_rad: float,
    size_px: float,
    image_wh: tuple[int, int],
    fence_px: Sequence[Point] | None,
    legs: int,
    reach_sizes: float = 4.0,
) -> list[Point]:
    """A path from the robot's point out and back `legs` times: [P, Q, P, Q, ...].

    Q lies reach_sizes robot sizes from P, ahead of the robot where that stays inside the
    picture's margin and the fence (the floor that was wandered), else in whichever of
    the other seven directions reaches farthest (the robot turns there first)."""
    w, h = image_wh
    margin = size_px

    def fits(q: Point) -> bool:
        on_image = margin <= q[0] <= w - margin and margin <= q[1] <= h - margin
        return on_image and (fence_px is None or inside(q, fence_px))

    def farthest(a: float) -> tuple[float, Point]:
        for f in np.linspace(reach_sizes, 1.5, 6):
            q = (start_px[0] + f * size_px * math.cos(a), start_px[1] - f * size_px * math.sin(a))
            if fits(q):
                return float(f), q
        return 0.0, start_px

    reaches = [farthest(phi_rad + k * math.pi / 4) for k in range(8)]
    # Straight ahead when there is room for half the reach: no turn before the first leg.
    best = reaches[0] if reaches[0][0] >= reach_sizes / 2 else max(reaches, key=lambda r: r[0])
    if best[0] == 0.0:
        raise ValueError(f"no room for a path of 1.5 robot sizes from {start_px}")
    q = best[1]
    p = (float(start_px[0]), float(start_px[1]))
    return [p if i % 2 == 0 else (float(q[0]), float(q[1])) for i in range(legs + 1)]

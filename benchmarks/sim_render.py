"""Rendering plus stepping cost per simulated frame, for every room at two resolutions.

Each frame is what `Simulation.capture` does in lockstep: advance the robot and the
actors by one frame period (at the default 120 Hz motion substeps), render the camera
with TinyRenderer, and compute the ground truth (mask box and the silhouette render for
the visible fraction). The robot drives, so the scene changes between frames. Two
simulations take the same drive side by side: one renders windows about what moves over
the still room (the default), the other whole frames; their pixels are compared.

    .venv/bin/python -m benchmarks.sim_render            # writes benchmarks/results/sim_render.json
    .venv/bin/python -m benchmarks.sim_render --frames 10
    .venv/bin/python -m benchmarks.sim_render --profile tiny   # one room, 2 frames a size
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from benchmarks.common import add_profile_args, results_file
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.rooms import ROOMS
from camservo.sim.world import Simulation
from camservo.types import Twist

RESOLUTIONS = {"ms_320x240": (320, 240), "ms_640x480": (640, 480)}
PROFILES = {
    "full": {"rooms": list(ROOMS), "frames": 40, "warmup": 3},
    "quick": {"rooms": list(ROOMS), "frames": 10, "warmup": 3},
    "tiny": {"rooms": ["office_1"], "frames": 2, "warmup": 1},
}


def machine_description() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    system = f"{platform.system()} {platform.release()}"
    return f"{model}, {cores} cores usable, {system}, Python {platform.python_version()}"


def frame_costs(
    room: str, width_px: int, height_px: int, frames: int, warmup: int = 3
) -> dict[str, float]:
    """Mean ms a capture with windows and with whole frames, side by side on the same
    drive, and the largest fraction of pixels (any channel off by more than 3) where the
    two differ in a frame."""
    camera = CameraConfig(width_px=width_px, height_px=height_px)
    sims = [
        Simulation(SimConfig(room=room, camera=camera, seed=0, render_windows=windows))
        for windows in (True, False)
    ]
    try:
        times_ms: list[list[float]] = [[], []]
        worst = 0.0
        for i in range(warmup + frames):
            images = []
            for sim, times in zip(sims, times_ms, strict=True):
                sim.command(Twist(0.3, 0.6 if (i // 15) % 2 else -0.6))
                t0 = time.perf_counter()
                images.append(sim.capture()[1].image_bgr)
                if i >= warmup:
                    times.append((time.perf_counter() - t0) * 1000.0)
            diff = np.abs(images[0].astype(int) - images[1].astype(int)).max(axis=2)
            worst = max(worst, float((diff > 3).mean()))
        # Means, not medians: the still room's render, once a lighting step, is part of it.
        return {
            "windows_ms": statistics.fmean(times_ms[0]),
            "whole_ms": statistics.fmean(times_ms[1]),
            "differing_px_fraction": worst,
        }
    finally:
        for sim in sims:
            sim.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--frames", type=int, help="timed frames per room and size (full: 40)")
    parser.add_argument("--out", type=Path, help="the results file (default from --results)")
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    frames = args.frames or prof["frames"]

    machine = machine_description()
    results: dict[str, dict[str, float]] = {}
    for room in prof["rooms"]:
        row: dict[str, float] = {}
        for key, (w, h) in RESOLUTIONS.items():
            cost = frame_costs(room, w, h, frames, prof["warmup"])
            row[key] = round(cost["windows_ms"], 1)
            row[f"{key}_whole"] = round(cost["whole_ms"], 1)
            row[f"differing_px_fraction_{key.removeprefix('ms_')}"] = round(
                cost["differing_px_fraction"], 5
            )
        results[room] = row

    title = f"Simulated frame cost, mean ms (render + step + truth)\n{machine}"
    table = Table(title=title)
    table.add_column("room")
    for key in RESOLUTIONS:
        size = key.removeprefix("ms_")
        table.add_column(f"{size} windows", justify="right")
        table.add_column(f"{size} whole", justify="right")
    for room, row in results.items():
        table.add_row(room, *(f"{row[c]:.1f}" for k in RESOLUTIONS for c in (k, f"{k}_whole")))
    Console().print(table)

    out = results_file(args, "sim_render")
    out.write_text(json.dumps({"machine": machine, "rooms": results}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Rendering plus stepping cost per simulated frame, for every room at two resolutions.

Each frame is what `Simulation.capture` does in lockstep: advance the robot and the
actors by one frame period (at the default 120 Hz motion substeps), render the camera
with TinyRenderer, and compute the ground truth (mask box and the silhouette render for
the visible fraction). The robot drives, so the scene changes between frames.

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


def median_frame_ms(
    room: str, width_px: int, height_px: int, frames: int, warmup: int = 3
) -> float:
    config = SimConfig(
        room=room, camera=CameraConfig(width_px=width_px, height_px=height_px), seed=0
    )
    sim = Simulation(config)
    try:
        times_ms = []
        for i in range(warmup + frames):
            sim.command(Twist(0.3, 0.6 if (i // 15) % 2 else -0.6))
            t0 = time.perf_counter()
            sim.capture()
            if i >= warmup:
                times_ms.append((time.perf_counter() - t0) * 1000.0)
        return statistics.median(times_ms)
    finally:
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
        results[room] = {
            key: round(median_frame_ms(room, w, h, frames, prof["warmup"]), 1)
            for key, (w, h) in RESOLUTIONS.items()
        }

    table = Table(title=f"Simulated frame cost, median ms (render + step + truth)\n{machine}")
    table.add_column("room")
    for key in RESOLUTIONS:
        table.add_column(key.removeprefix("ms_"), justify="right")
    for room, row in results.items():
        table.add_row(room, *(f"{row[k]:.1f}" for k in RESOLUTIONS))
    Console().print(table)

    out = results_file(args, "sim_render")
    out.write_text(json.dumps({"machine": machine, "rooms": results}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

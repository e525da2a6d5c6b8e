"""Print the README's result tables (Markdown) from benchmarks/results/*.json.

.venv/bin/python -m benchmarks.tables [--results DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.common import RESULTS


def sim_render_table(data: dict) -> str:
    rows = [
        "| room | 320x240 windows (ms) | 320x240 whole (ms) "
        "| 640x480 windows (ms) | 640x480 whole (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for room, r in data["rooms"].items():
        rows.append(
            f"| {room} | {r['ms_320x240']} | {r['ms_320x240_whole']} "
            f"| {r['ms_640x480']} | {r['ms_640x480_whole']} |"
        )
    return "\n".join(rows)


def detector_table(data: dict) -> str:
    head = (
        "| room | robot | labels IoU linear | labels IoU best (method) | mAP50 | recall50 "
        "| centre err (px) | wall (s) |"
    )
    rows = [head, "|---|---|---:|---:|---:|---:|---:|---:|"]
    for room, robots in data["rooms"].items():
        for robot, r in robots.items():
            rows.append(
                f"| {room} | {robot} | {r['interp_linear_iou']:.3f} | {r['interp_best_iou']:.3f} "
                f"({r['interp_best_method']}) | {r['map50']:.3f} | {r['recall50']:.3f} "
                f"| {r['centre_err_px']:.2f} | {r['wall_s']:.0f} |"
            )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=RESULTS, help="the results folder")
    args = parser.parse_args(argv)
    for name, table in (("sim_render", sim_render_table), ("detector", detector_table)):
        path = args.results / f"{name}.json"
        if path.exists():
            print(f"{name}:\n\n{table(json.loads(path.read_text()))}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

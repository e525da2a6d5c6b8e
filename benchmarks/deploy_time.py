"""A deployment on a laptop CPU: the demo's wall time per step and the figures it deploys.

Runs `camservo demo` (the default profile: the fast deployment, learning the heading
while it wanders) in a fresh folder and gathers, beside its times and figures, what the
orientation benchmarks measured for the shipped default: its clean training minutes per
room (benchmarks/orient_train_time.py) and Table I's medians against the labels on full
and scarce data (benchmarks/orientation.py). Time it alone on the machine.

    .venv/bin/python -m benchmarks.deploy_time              # the demo, then the tables
    .venv/bin/python -m benchmarks.deploy_time --demo-dir runs/demo-X   # a demo already run

Writes benchmarks/results/deploy_time.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from benchmarks.common import (
    add_profile_args,
    read_json,
    results_dir,
    results_file,
    suffix_of,
    work_root,
)
from benchmarks.orientation_rows import DEFAULT_MODEL

DEMO_PROFILE = {"full": "default", "quick": "default", "tiny": "tiny"}


def machine() -> str:
    return f"{platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores".replace(
        " ,", ","
    )


def run_demo_once(root: Path, profile: str) -> tuple[dict, float]:
    from camservo.deploy.demo import run_demo

    t0 = time.monotonic()
    run_demo(root, profile=DEMO_PROFILE[profile])
    return json.loads((root / "summary.json").read_text()), time.monotonic() - t0


def orientation_figures(results: Path, suffix: str) -> dict:
    """Per room: the default's clean training minutes and Table I medians (labels)."""
    timing = read_json(results / f"orient_train_time{suffix}.json")
    table = read_json(results / f"orientation{suffix}.json")
    rooms = timing.get("models", {}).get(DEFAULT_MODEL, {}).get("rooms", {})
    train_min = {room: r["first_training_min"] for room, r in rooms.items()}
    full, scarce = {}, {}
    for room, r in table.get("rooms", {}).items():
        if r.get("default_full"):
            full[room] = r["default_full"]["median_deg_labels"]
        if r.get("default_scarce"):
            scarce[room] = r["default_scarce"]["median_deg_labels"]
    return {
        "orient_train_min": train_min,
        "table_full_median_deg_labels": full,
        "table_scarce_median_deg_labels": scarce,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--work", type=Path, help="default: runs/bench_deploy_time")
    parser.add_argument("--demo-dir", type=Path, help="a finished demo's folder: no new run")
    args = parser.parse_args(argv)
    if args.demo_dir is not None:
        summary = read_json(args.demo_dir / "summary.json")
        wall_s = summary["total_s"]
    else:
        work = args.work or work_root(args.profile) / "bench_deploy_time"
        root = work / time.strftime("demo-%Y%m%d-%H%M%S")
        summary, wall_s = run_demo_once(root, args.profile)
    suffix = suffix_of(args.profile)
    result = {
        "machine": machine(),
        "command": "python -m benchmarks.deploy_time",
        "demo_wall_s": wall_s,
        "steps_s": summary["step_s"],
        "wander_minutes": summary["wander_minutes"],
        "wander_ended_on_plateau": summary.get("wander_heading_learned"),
        "heading_median_deg_labels": summary["heading_median_deg_labels"],
        "heading_median_deg_true": summary["heading_median_deg_true"],
        "follow_completed": summary["follow_completed"],
        "follow_max_xte_m": summary["follow_max_xte_m"],
        **orientation_figures(results_dir(args), suffix),
    }
    out = results_file(args, "deploy_time")
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

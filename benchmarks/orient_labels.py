"""Box-to-box heading labels against the true heading: interval, motion and box-size sweeps.

Needs deployments whose wander recordings came from the simulator (they hold truth), for
example the 45-minute wanders of benchmarks/orientation.py:

    .venv/bin/python -m benchmarks.orient_labels    # orientation's five full wanders
    .venv/bin/python -m benchmarks.orient_labels \\
        -d runs/bench_orient/full/office_1 runs/bench_orient/full/workshop

Each recording is read once; the sweeps relabel it in memory, so the deployments' own
label files are left as they are. Writes benchmarks/results/orient_labels.json and
prints the tables.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import ORIENT_ROOMS, add_profile_args, orient_rooms, results_file
from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig
from camservo.orient.metrics import error_summary
from camservo.orient.steps import read_wander_track


def label_row(track, true_phi: np.ndarray, cfg: OrientLabelConfig) -> dict:
    labels = track.labels(cfg)
    idx = labels.labelled
    stats = error_summary(labels.phi_rad[idx], true_phi[idx])
    row = {
        "interval_s": cfg.interval_s,
        "min_move_px": cfg.min_move_px,
        "min_move_box": cfg.min_move_box,
        "max_interval_s": cfg.longest_interval_s,
        "max_size_ratio": cfg.max_size_ratio,
        "labelled_share": len(idx) / len(true_phi),
        **stats,
    }
    print(
        f"  interval {cfg.interval_s:4.1f}-{cfg.longest_interval_s:4.1f} s  move "
        f"{cfg.min_move_px:4.1f} px {cfg.min_move_box:4.2f} boxes  size ratio "
        f"{cfg.max_size_ratio or '-':>4}  labelled {row['labelled_share']:.3f}  median "
        f"{stats['median_deg']:.2f}  p90 {stats['p90_deg']:.2f}  flips {stats['flip_rate']:.4f}"
    )
    return row


def sweep_room(
    deployment: Path, intervals, moves, box_moves, ratios, size_intervals
) -> tuple[str, dict]:
    deploy = open_deployment(deployment)
    room = deploy.load_config().sim.room
    track = read_wander_track(deploy)
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])
    base = deploy.load_config().orient_labels
    print(f"{room} ({deployment}):")
    # Fixed pixels and one interval: the labels of Table I.
    fixed = {"min_move_box": 0.0}
    rows = [
        label_row(
            track,
            true_phi,
            base.model_copy(
                update={"interval_s": i, "max_interval_s": i, "min_move_px": m, **fixed}
            ),
        )
        for i in intervals
        for m in moves
    ]
    box_rows = [
        label_row(track, true_phi, base.model_copy(update={"min_move_box": m})) for m in box_moves
    ]
    size_rows = [
        label_row(track, true_phi, base.model_copy(update={"interval_s": i, "max_size_ratio": r}))
        for i in size_intervals
        for r in [None, *ratios]
    ]
    minutes = float(track.times_s[-1] - track.times_s[0]) / 60.0
    return room, {
        "wander_minutes": minutes,
        "rows": rows,
        "box_rows": box_rows,
        "size_rows": size_rows,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("-d", "--deployments", type=Path, nargs="+", help="default: the rooms")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--intervals", type=float, nargs="+", default=[0.3, 0.5, 1.0, 1.5])
    parser.add_argument("--moves", type=float, nargs="+", default=[4.0, 8.0, 16.0])
    parser.add_argument(
        "--box-moves",
        type=float,
        nargs="+",
        default=[0.1, 0.15, 0.3],
        help="motion thresholds in box sizes, at the default intervals",
    )
    parser.add_argument("--size-ratios", type=float, nargs="+", default=[1.1, 1.15, 1.2, 1.3, 1.5])
    parser.add_argument(
        "--size-intervals",
        type=float,
        nargs="+",
        default=[1.0, 1.5],
        help="intervals at which the size ratios are swept",
    )
    parser.add_argument("--out", type=Path, help="the results file (default from --results)")
    args = parser.parse_args(argv)
    args.deployments = args.deployments or orient_rooms(args, ORIENT_ROOMS[args.profile])
    rooms = dict(
        sweep_room(
            d, args.intervals, args.moves, args.box_moves, args.size_ratios, args.size_intervals
        )
        for d in args.deployments
    )
    out = results_file(args, "orient_labels")
    out.write_text(json.dumps({"rooms": rooms}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The windowed detector against the whole-frame one, on a recorded wander, vs the true box.

    .venv/bin/python -m benchmarks.detector_window   # orientation's full workshop wander
    .venv/bin/python -m benchmarks.detector_window --deployment runs/bench_orient/full/workshop

Runs both on the first --frames frames of the deployment's wander recording (640x480)
and writes benchmarks/results/detector_window.json: ms per frame, median IoU to the true
box, median and p90 centre error, and how often the window had to fall back.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_rooms, results_file
from camservo.deployment import open_deployment
from camservo.detect.detector import RobotTracker
from camservo.detect.steps import load_deployment_detector
from camservo.detect.window import WindowedDetector
from camservo.io.recording import Recording

# the room and the first frames of its wander
PROFILES = {
    "full": {"room": "workshop", "frames": 600},
    "quick": {"room": "office_1", "frames": 600},
    "tiny": {"room": "office_1", "frames": 20},
}


def score(detector, frames, truths) -> dict[str, float]:
    tracker = RobotTracker()
    t0 = time.perf_counter()
    chosen = [tracker.choose(detector.detect(f), f.t_s) for f in frames]
    ms = 1000 * (time.perf_counter() - t0) / len(frames)
    pairs = [(c.box, t.box) for c, t in zip(chosen, truths, strict=True) if c and t.box]
    ious = [b.iou(t) for b, t in pairs]
    err = [float(np.hypot(*np.subtract(b.centre_px, t.centre_px))) for b, t in pairs]
    return {
        "ms_per_frame": ms,
        "found_share": len(pairs) / max(1, sum(t.box is not None for t in truths)),
        "median_iou": float(np.median(ious)),
        "median_centre_err_px": float(np.median(err)),
        "p90_centre_err_px": float(np.percentile(err, 90)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="default: the profile's room")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--frames", type=int, help="default: the profile's (full: 600)")
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.deployment = args.deployment or orient_rooms(args, [prof["room"]])[0]
    args.frames = args.frames or prof["frames"]
    deploy = open_deployment(args.deployment)
    windowed = load_deployment_detector(deploy)
    if not isinstance(windowed, WindowedDetector):
        raise SystemExit(f"{deploy.detector_dir} has no window model")
    with Recording(deploy.wander_recording) as rec:
        n = min(args.frames, len(rec))
        frames = [rec.frame(i) for i in range(n)]
        truths = rec.truths()[:n]
    result = {
        "command": f"python -m benchmarks.detector_window --deployment {args.deployment}",
        "frames": n,
        "whole_frame": score(windowed.whole, frames, truths),
        "windowed": score(windowed, frames, truths),
        "window_fallbacks": windowed.whole_frame_runs,
    }
    results_file(args, "detector_window").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

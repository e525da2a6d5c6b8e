"""Detector scores of the robot and of false boxes on recorded wanders (simulator truth).

A recorded detection counts as the robot when its centre is within 30 px of the true
box's, and as false otherwise (or when the robot is not in view). The window detector
searches the whole frame when its best box scores under detector.window_sure_score; this
shows where that threshold falls between the two.

    .venv/bin/python -m benchmarks.detector_scores     # orientation's five full wanders
    .venv/bin/python -m benchmarks.detector_scores runs/bench_orient/full/office_1 ...

Writes benchmarks/results/detector_scores.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from benchmarks.common import results_file, wander_analysis_args
from camservo.deployment import open_deployment
from camservo.detect.config import DetectorTrainConfig
from camservo.io.recording import Recording

SAME_PX = 30.0


def scores(deployment: Path) -> tuple[np.ndarray, np.ndarray]:
    """(scores of detections of the robot, scores of false detections)."""
    with Recording(open_deployment(deployment).wander_recording) as rec:
        truths, detections = rec.truths(), rec.detections()
    robot, false = [], []
    for truth, (_, box, score) in zip(truths, detections, strict=True):
        if box is None:
            continue
        if truth.box is None:
            false.append(score)
            continue
        (u, v), (tu, tv) = box.centre_px, truth.box.centre_px
        (robot if np.hypot(u - tu, v - tv) < SAME_PX else false).append(score)
    return np.array(robot), np.array(false)


def percentiles(x: np.ndarray, ps: list[float]) -> dict[str, float] | None:
    return {f"p{p:g}": float(np.percentile(x, p)) for p in ps} if x.size else None


def main(argv: list[str] | None = None) -> int:
    args = wander_analysis_args(__doc__.splitlines()[0], argv)
    out = results_file(args, "detector_scores")
    sure = DetectorTrainConfig().window_sure_score
    rows = {}
    for deployment in args.deployments:
        robot, false = scores(deployment)
        rows[str(deployment)] = {
            "robot_frames": int(robot.size),
            "robot_scores": percentiles(robot, [0.5, 1, 5, 50]),
            "robot_share_below_sure": float(np.mean(robot < sure)) if robot.size else None,
            "false_frames": int(false.size),
            "false_scores": percentiles(false, [50, 90, 99, 100]),
            "false_share_below_sure": float(np.mean(false < sure)) if false.size else None,
        }
        print(deployment, json.dumps(rows[str(deployment)]))
    out.write_text(json.dumps({"window_sure_score": sure, "rows": rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

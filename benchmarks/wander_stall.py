"""How far the robot's box moves over stall_s of straight driving, in box widths.

The wander stops when its box moved less than stall_box_widths over stall_s of driving
(camservo.wander.controller). This measures that quantity, as the controller computes it
(the farthest the box has been from its current place within the window), on recorded
wanders: healthy ones, where it must stay above the threshold, and any with a latched
false box, where it must fall below. The follow loop's stop (safety.stall_travel_m of
commanded travel) is measured on the same wanders, as the straight driving that covers
that travel at the wander's speed ("follow" in the results).

    .venv/bin/python -m benchmarks.wander_stall     # orientation's five full wanders
    .venv/bin/python -m benchmarks.wander_stall \\
        runs/bench_orient/full/office_1 runs/bench_orient/full/workshop

Writes benchmarks/results/wander_stall.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from benchmarks.common import results_file, wander_analysis_args
from camservo.control.config import SafetyConfig
from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.wander.controller import WanderConfig


def still_box_widths(deployment: Path, stall_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Per frame at the end of stall_s of straight driving: how far the box moved, in widths,
    and whether every box in the window was the robot (IoU >= 0.3 with the true box)."""
    with Recording(open_deployment(deployment).wander_recording) as rec:
        detections, commands, times_s = rec.detections(), rec.commands(), rec.times_s.copy()
        truths = rec.truths()
    boxes = np.array([b.xyxy_px if b is not None else (np.nan,) * 4 for _, b, _ in detections])
    bottom = np.stack([(boxes[:, 0] + boxes[:, 2]) / 2, boxes[:, 3]], axis=1)
    width = boxes[:, 2] - boxes[:, 0]
    straight = np.array([tw.v_mps > 0 and tw.omega_radps == 0 for _, tw in commands])
    on_robot = np.array(
        [
            b is None or (t.box is not None and b.iou(t.box) >= 0.3)
            for (_, b, _), t in zip(detections, truths, strict=True)
        ]
    )
    moved, robot = [], []
    start = 0
    for i in range(len(times_s)):
        while times_s[start] < times_s[i] - stall_s:
            start += 1
        window = slice(start, i + 1)
        if (
            not np.isfinite(width[i])
            or times_s[i] - times_s[start] < stall_s - 1e-6
            or not straight[window].all()
        ):
            continue
        moved.append(np.nanmax(np.hypot(*(bottom[window] - bottom[i]).T)) / width[i])
        robot.append(bool(on_robot[window].all()))
    return np.array(moved), np.array(robot, bool)


def main(argv: list[str] | None = None) -> int:
    args = wander_analysis_args(__doc__.splitlines()[0], argv)
    out = results_file(args, "wander_stall")
    cfg, safety = WanderConfig(), SafetyConfig()
    windows_s = {
        "wander": cfg.stall_s,
        "follow": safety.stall_travel_m / cfg.v_mps,
        "2 s, the wander's first setting": 2.0,
    }
    rows: dict[str, dict] = {}
    for deployment in args.deployments:
        measured = {w: still_box_widths(deployment, w) for w in set(windows_s.values())}
        for name, window_s in windows_s.items():
            moved, on_robot = measured[window_s]
            below = moved < cfg.stall_box_widths
            rows.setdefault(str(deployment), {})[name] = {
                "window_s": window_s,
                "windows": int(moved.size),
                "p0.1": float(np.percentile(moved, 0.1)),
                "p1": float(np.percentile(moved, 1)),
                "median": float(np.median(moved)),
                "share_below_threshold": float(np.mean(below)),
                # by ground truth: windows whose boxes were all on the robot, and the rest
                "robot_windows": int(on_robot.sum()),
                "robot_p0.1": float(np.percentile(moved[on_robot], 0.1)),
                "robot_min": float(moved[on_robot].min()),
                "robot_below_threshold": int(below[on_robot].sum()),
                "false_box_windows": int((~on_robot).sum()),
                "false_box_below_threshold": int(below[~on_robot].sum()),
            }
        print(deployment, json.dumps(rows[str(deployment)]))
    result = {
        "stall_s": cfg.stall_s,
        "stall_travel_m": safety.stall_travel_m,
        "wander_v_mps": cfg.v_mps,
        "stall_box_widths": cfg.stall_box_widths,
        "rows": rows,
    }
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Robots of other shapes and sizes (issue 27): spin labels, detector and headings.

For each robot and room, in a fresh deployment folder: the spin procedure (lockstep,
640x480 at 15 fps, the deployment's spin settings) with the simulated operator's boxes
(true box and 2 px of noise), then `camservo label spins` with the default method, and
linear interpolation beside it. Each label is scored against the true box on frames
where at least half of the robot is visible: the median IoU, the share under IoU 0.5,
and per spin how many frames kept a box of their own (the rest fell back). The detector
part then trains the detector step on those labels and scores it on another recording
of the room as benchmarks/detector.py does (mAP50, recall and centre error of the
run-time path). The heading parts (benchmarks/any_robot_heading.py) wander 10 minutes on
that detector, count the labels per 30-degree sector and train and score the heading
network per sector of the true heading.

The robots: longbot (0.5 x 0.25 m, turns about its rear axle) and minibot (0.18 m
across), the two the issue added, and the turtlebot2 and the husky, whose labels must
not get worse. Results go to benchmarks/results/any_robot.json after every run.

    .venv/bin/python -m benchmarks.any_robot
    .venv/bin/python -m benchmarks.any_robot --robots longbot --rooms workshop
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np

from benchmarks.any_robot_heading import (
    heading,
    heading_labels,
    robot_trials,
    steering_comparison,
)
from benchmarks.common import (
    TINY_CAMERA,
    TINY_DETECTOR,
    add_profile_args,
    results_file,
    work_root,
)
from benchmarks.detector import MEASURED as DETECTOR_MEASURED
from benchmarks.detector import MIN_VISIBLE, room_robot_args, scores_on_test_recording, spin_step
from camservo.deploy.devices import open_devices
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.detect.steps import train_detector
from camservo.io.recording import Recording
from camservo.spin.steps import label_spins, load_annotations
from camservo.types import Box

NEW_ROBOTS = ["longbot", "minibot"]
PARTS = ("spin_labels", "detector", "heading_labels", "heading", "trials")
PROFILES = {
    "full": {
        "robots": [*NEW_ROBOTS, "turtlebot2", "husky"],
        "rooms": ["office_1", "workshop"],
        "camera": {"width_px": 640, "height_px": 480, "fps": 15},
        "spin": {},
        **{k: DETECTOR_MEASURED[k] for k in ("test_camera", "test_seconds", "detector")},
        # The issue's 10-minute wander at the wanders' 5 frames a second; its last 3
        # minutes are the heading network's test.
        "wander_minutes": 10.0,
        "wander_fps": 5,
        "orient": {"test_minutes": 3.0},
        "trial_runs": 8,
        "trial_fps": 10.0,
        "trial_max_run_s": 300.0,
    },
    "tiny": {
        "robots": ["longbot"],
        "rooms": ["office_1"],
        "camera": TINY_CAMERA,
        "spin": {"places": 3, "turns": 1},
        "test_camera": TINY_CAMERA | {"fps": 5},
        "test_seconds": 3.0,
        # One epoch: a smoke run of the part's code, not a detector (detector.py's tiny
        # profile trains the one the benchmarks after it use).
        "detector": TINY_DETECTOR | {"epochs": 1},
        "wander_minutes": 0.5,
        "wander_fps": 5,
        "orient": {
            "test_minutes": 0.1,
            "epochs": 1,
            "min_steps": 0,
            "batch": 16,
            "workers": 0,
            "net": {"crop_px": 48},
        },
        "trial_runs": 1,
        "trial_fps": 5.0,
        "trial_max_run_s": 8.0,
    },
}
PROFILES["quick"] = PROFILES["full"] | {"robots": NEW_ROBOTS, "rooms": ["office_1"]}


def label_ious(labels, truths) -> dict[int, list[float]]:
    """Per spin, the IoU of each label with the true box where half the robot shows."""
    ious: dict[int, list[float]] = {}
    for item in labels.frames:
        truth = truths[item.frame]
        if truth.box is None or truth.visible_fraction < MIN_VISIBLE:
            continue  # an actor in front: the true box is only the visible part
        ious.setdefault(item.spin, []).append(Box.from_xyxy(item.box_xyxy_px).iou(truth.box))
    return ious


def scores(ious: dict[int, list[float]]) -> dict[str, float]:
    every = np.concatenate([np.asarray(v) for v in ious.values()])
    return {
        "iou_median": round(float(np.median(every)), 4),
        "iou_under_05": round(float(np.mean(every < 0.5)), 4),
        "worst_spin_iou_under_05": round(
            max(float(np.mean(np.asarray(v) < 0.5)) for v in ious.values()), 4
        ),
    }


def _config(robot: str, room: str, seed: int, prof: dict) -> DeploymentConfig:
    sim = {"room": room, "robot": robot, "camera": prof["camera"], "seed": seed}
    over = {"sim": sim, "spin": prof["spin"], "detector": prof.get("detector", {})}
    return DeploymentConfig.model_validate(over)


def spin_labels(root: Path, cfg: DeploymentConfig, seed: int) -> dict:
    """The spin step and its labels in a fresh deployment at root, scored."""
    shutil.rmtree(root, ignore_errors=True)
    deploy = open_deployment(root, create=True)
    deploy.save_config(cfg)
    t0 = time.monotonic()
    spin_step(deploy, cfg, seed)
    spin_s = time.monotonic() - t0
    with Recording(deploy.spin_recording) as rec:
        truths = rec.truths()
    linear = scores(label_ious(label_spins(deploy, "linear").labels, truths))
    t0 = time.monotonic()
    with open_devices(cfg, seed=seed) as devices:  # the simulated operator draws more boxes
        labelled = label_spins(deploy, cfg.spin.interpolation, operator=devices.operator)
    label_s = time.monotonic() - t0
    more_boxes = sum(len(s.more_boxes) for s in load_annotations(deploy).spins)
    default = scores(label_ious(labelled.labels, truths))
    return {
        "spin_label_method": cfg.spin.interpolation,
        "spin_label_iou_median": default["iou_median"],
        "spin_label_iou_under_05": default["iou_under_05"],
        "spin_label_worst_spin_iou_under_05": default["worst_spin_iou_under_05"],
        "spin_label_frames": len(labelled.labels.frames),
        "spin_label_fallbacks": labelled.fallbacks,
        "spin_label_refined_per_spin": [round(c.refined / c.frames, 3) for c in labelled.spins],
        "spin_more_boxes_drawn": more_boxes,
        "spin_label_linear_iou_median": linear["iou_median"],
        "spin_label_linear_iou_under_05": linear["iou_under_05"],
        "spin_s": round(spin_s, 1),
        "label_s": round(label_s, 1),
    }


def detector(root: Path, cfg: DeploymentConfig, seed: int, prof: dict) -> dict:
    """The detector step on the deployment's spin labels, scored on another recording of
    the room as benchmarks/detector.py scores it."""
    trained = train_detector(open_deployment(root), cfg.detector)
    return {
        **scores_on_test_recording(root, cfg, trained, prof, seed),
        "detector_val_map50": round(trained.map50, 4),
        "detector_step_s": round(trained.total_s, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    room_robot_args(parser, "bench_any_robot")
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=PARTS,
        default=list(PARTS),
        help="detector reads the deployment the spin_labels part made",
    )
    parser.add_argument(
        "--compare-steering",
        action="store_true",
        help="heading_labels: also a wander with wander.steer_to_coverage off",
    )
    parser.add_argument(
        "--compare-balance",
        action="store_true",
        help="heading: also a network trained without orient.balance_sectors",
    )
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    work = args.work or work_root(args.profile) / "bench_any_robot"
    out = results_file(args, "any_robot")
    results = json.loads(out.read_text()) if out.exists() else {"robots": {}}
    results["command"] = "python -m benchmarks.any_robot"
    for robot in args.robots or prof["robots"]:
        for room in args.rooms or prof["rooms"]:
            t0 = time.monotonic()
            cfg = _config(robot, room, args.seed, prof)
            root = work / f"{room}_{robot}"
            row = results["robots"].setdefault(robot, {}).setdefault(room, {})
            if "spin_labels" in args.parts:
                row.update(spin_labels(root, cfg, args.seed))
            if "detector" in args.parts:
                row.update(detector(root, cfg, args.seed, prof))
            if "heading_labels" in args.parts:
                row.update(heading_labels(root, cfg, prof))
                if args.compare_steering:
                    row.update(steering_comparison(root, cfg, prof))
            if "heading" in args.parts:
                row.update(heading(root, cfg, prof))
                if args.compare_balance:
                    row.update(heading(root, cfg, prof, balance=False))
            if "trials" in args.parts:
                row.update(robot_trials(root, room, prof))
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(results, indent=2) + "\n")
            print(f"{robot} {room}: {row} ({time.monotonic() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The detector step measured in the simulator, for every room and robot (issue 3's table).

For each room and robot, in a fresh deployment folder:
  1. spin procedure (lockstep, 640x480), simulated operator boxes (true box + 2 px noise);
  2. spin labels by linear and by motion interpolation, scored against the true boxes;
  3. the detector trained (default DetectorTrainConfig) on the better labels;
  4. a different recording of the room (random drive elsewhere, actors, drifting light)
     scored against the true boxes: mAP50 (Ultralytics val), and recall at IoU 0.5 and
     median centre error of the box the run-time path picks (ONNX Runtime + tracker), and
     the median error against the truth of the heading labels made from its boxes.
wall_s is steps 1 to 3; step_s is step 3 alone (dataset, training, export: the
`camservo train detector` step). Results go to
benchmarks/results/detector.json after every room, so a long run keeps what it measured.

    .venv/bin/python -m benchmarks.detector                   # everything (hours)
    .venv/bin/python -m benchmarks.detector --rooms office_1 --robots turtlebot2
    .venv/bin/python -m benchmarks.detector --rooms office_1 --robots turtlebot2 \
        --detector-model yolov8n.yaml --out benchmarks/results/detector_from_scratch.json
    .venv/bin/python -m benchmarks.detector --profile quick   # the rooms orientation quick needs
    .venv/bin/python -m benchmarks.detector --profile tiny    # a smoke run, 320x240
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import cv2
import numpy as np

from benchmarks.common import (
    ORIENT_ROOMS,
    TINY_CAMERA,
    TINY_DETECTOR,
    add_profile_args,
    results_file,
    work_root,
)
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.detect.dataset import yolo_label
from camservo.detect.detector import OnnxDetector, RobotTracker
from camservo.detect.steps import train_detector
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig
from camservo.orient.metrics import error_summary
from camservo.orient.steps import WanderTrack
from camservo.sim.config import CameraConfig
from camservo.sim.rooms import ROOMS
from camservo.sim.session import record
from camservo.spin.steps import label_spins
from camservo.types import Box

MIN_VISIBLE = 0.5  # a test frame counts as showing the robot from this visible fraction
MEASURED = {
    "camera": {"width_px": 640, "height_px": 480, "fps": 15},
    "test_camera": {"width_px": 640, "height_px": 480, "fps": 10},
    "test_seconds": 40.0,
    "spin": {},  # the deployment's defaults
    "detector": {},
}
PROFILES = {
    "full": MEASURED | {"rooms": list(ROOMS), "robots": ["turtlebot2", "husky"]},
    # the rooms benchmarks/orientation.py --profile quick reads, with its robot
    "quick": MEASURED | {"rooms": ORIENT_ROOMS["quick"], "robots": ["turtlebot2"]},
    # A smoke run: three one-turn spins at 320x240 and the fewest epochs (common.py) that
    # give the steps after it boxes on the robot.
    "tiny": {
        "rooms": ORIENT_ROOMS["tiny"],
        "robots": ["turtlebot2"],
        "camera": TINY_CAMERA,
        "test_camera": TINY_CAMERA | {"fps": 5},
        "test_seconds": 3.0,
        "spin": {"places": 3, "turns": 1},
        "detector": TINY_DETECTOR,
    },
}


def outputs(work: Path, profile: str) -> list[Path]:
    """What the benchmarks after this one read: each room's turtlebot2 detector."""
    rooms = PROFILES[profile]["rooms"]
    return [work / f"{room}_turtlebot2" / "detector" / "detector.onnx" for room in rooms]


def deployment_config(room: str, robot: str, prof: dict, seed: int) -> DeploymentConfig:
    sim = {"room": room, "robot": robot, "camera": prof["camera"], "seed": seed}
    over = {"sim": sim, "spin": prof["spin"], "detector": prof["detector"]}
    return DeploymentConfig.model_validate(over)  # validated: a mistyped key fails here


def spin_step(deploy, cfg: DeploymentConfig, seed: int) -> None:
    """The spin step in the simulator; the simulated operator draws the boxes."""
    from camservo.deploy.devices import open_devices
    from camservo.spin.procedure import spin

    with open_devices(cfg, seed=seed) as devices:
        spin(deploy, devices, cfg.spin)


def score_labels(labels, truths) -> tuple[float, float]:
    """Median IoU and centre error of the labels on frames that show the robot."""
    ious, errs = [], []
    for item in labels.frames:
        truth = truths[item.frame]
        if truth.box is None or truth.visible_fraction < MIN_VISIBLE:
            continue  # an actor in front: the true box is only the visible part
        true_box = truth.box
        box = Box.from_xyxy(item.box_xyxy_px)
        ious.append(box.iou(true_box))
        errs.append(float(np.hypot(*np.subtract(box.centre_px, true_box.centre_px))))
    return float(np.median(ious)), float(np.median(errs))


def yolo_test_set(recording: Path, out: Path) -> tuple[Path, list[int]]:
    """Whole test frames with their true boxes, in the YOLO layout, for Ultralytics val."""
    images, labels = out / "images" / "val", out / "labels" / "val"
    images.mkdir(parents=True)
    labels.mkdir(parents=True)
    positives = []
    with Recording(recording) as rec:
        truths = rec.truths()
        for i, frame in enumerate(rec.iter_frames()):
            truth = truths[i]
            w, h = frame.size_wh
            cv2.imwrite(
                str(images / f"{i:05d}.jpg"), frame.image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 95]
            )
            line = ""
            if truth.box is not None and truth.visible_fraction >= MIN_VISIBLE:
                line = yolo_label(truth.box, (0, 0), (w, h)) + "\n"
                positives.append(i)
            (labels / f"{i:05d}.txt").write_text(line)
    data = out / "data.yaml"
    data.write_text(
        f"path: {out.resolve()}\ntrain: images/val\nval: images/val\nnames:\n  0: robot\n"
    )
    return data, positives


def map50(weights: Path, data_yaml: Path, imgsz: int) -> float:
    from camservo.detect.yolo import _yolo

    metrics = _yolo()(str(weights)).val(
        data=str(data_yaml),
        imgsz=imgsz,
        batch=8,
        plots=False,
        device="cpu",
        verbose=False,
        rect=True,
    )
    return float(metrics.box.map50)


def runtime_path_scores(
    onnx: Path, recording: Path, conf: float, label_cfg: OrientLabelConfig
) -> tuple[float, float, float]:
    """Recall at IoU 0.5 and median centre error of the box the run-time path picks, and
    the median error against the truth of the heading labels made from those boxes."""
    detector, tracker = OnnxDetector(onnx, conf=conf), RobotTracker()
    hits, positives, errs = 0, 0, []
    with Recording(recording) as rec:
        truths, times_s, commands = rec.truths(), rec.times_s.copy(), rec.commands()
        boxes = np.full((len(times_s), 4), np.nan)
        for i, frame in enumerate(rec.iter_frames()):
            chosen = tracker.choose(detector.detect(frame), frame.t_s)
            if chosen is not None:
                boxes[i] = chosen.box.xyxy_px
            truth = truths[i]
            if truth.box is None or truth.visible_fraction < MIN_VISIBLE:
                continue
            positives += 1
            if chosen is not None and chosen.box.iou(truth.box) >= 0.5:
                hits += 1
                errs.append(
                    float(np.hypot(*np.subtract(chosen.box.centre_px, truth.box.centre_px)))
                )
    labels = WanderTrack(recording, times_s, boxes, commands).labels(label_cfg)
    true_phi = np.array([t.phi_image_rad for t in truths])
    label_err = error_summary(labels.phi_rad[labels.labelled], true_phi[labels.labelled])
    centre_err = float(np.median(errs)) if errs else float("nan")
    return hits / max(positives, 1), centre_err, label_err["median_deg"]


def scores_on_test_recording(
    root: Path, cfg: DeploymentConfig, trained, prof: dict, seed: int
) -> dict:
    """A trained detector on another recording of the room (random drive elsewhere,
    actors, drifting light) in root/test: mAP50, and recall and centre error of the box
    the run-time path picks."""
    test_camera = CameraConfig(**prof["test_camera"])
    test_cfg = cfg.sim.model_copy(update={"camera": test_camera, "seed": seed + 1000})
    shutil.rmtree(root / "test", ignore_errors=True)
    test_bag = root / "test" / "recording"
    test_bag.parent.mkdir(parents=True)
    record(test_cfg, prof["test_seconds"], "random", test_bag)
    data_yaml, _ = yolo_test_set(test_bag, root / "test" / "yolo")
    recall50, centre_err, label_err = runtime_path_scores(
        trained.onnx, test_bag, cfg.detector.conf, cfg.orient_labels
    )
    return {
        "map50": round(map50(trained.weights, data_yaml, cfg.detector.infer_imgsz), 4),
        "recall50": round(recall50, 4),
        "centre_err_px": round(centre_err, 2),
        "heading_label_err_deg": round(label_err, 2),
    }


def room_robot_args(parser: argparse.ArgumentParser, work: str) -> None:
    """--rooms, --robots, --work, --out and --seed, as the per-room-and-robot scripts take them."""
    parser.add_argument("--rooms", nargs="+", help="default: the profile's")
    parser.add_argument("--robots", nargs="+", help="default: the profile's")
    parser.add_argument("--work", type=Path, help=f"default: runs/{work}")
    parser.add_argument("--out", type=Path, help="the results file (default from --results)")
    parser.add_argument("--seed", type=int, default=0)


def run_one(room: str, robot: str, work: Path, seed: int, prof: dict) -> dict[str, float | str]:
    root = work / f"{room}_{robot}"
    shutil.rmtree(root, ignore_errors=True)
    deploy = open_deployment(root, create=True)
    cfg = deployment_config(room, robot, prof, seed)
    deploy.save_config(cfg)
    t0 = time.monotonic()
    spin_step(deploy, cfg, seed)
    with Recording(deploy.spin_recording) as rec:
        truths = rec.truths()
    scores = {}
    for method in ("linear", "motion"):
        scores[method] = score_labels(label_spins(deploy, method).labels, truths)
    best = max(scores, key=lambda m: scores[m][0])
    label_spins(deploy, best)
    trained = train_detector(deploy, cfg.detector)
    wall_s = time.monotonic() - t0
    return {
        "interp_linear_iou": round(scores["linear"][0], 4),
        "interp_linear_centre_err_px": round(scores["linear"][1], 2),
        "interp_best_iou": round(scores[best][0], 4),
        "interp_best_centre_err_px": round(scores[best][1], 2),
        "interp_best_method": best,
        **scores_on_test_recording(root, cfg, trained, prof, seed),
        "val_map50_on_spin_crops": round(trained.map50, 4),
        "epochs": trained.epochs,
        "hard_negatives": json.loads((deploy.detector_dir / "metrics.json").read_text())[
            "hard_negatives"
        ],
        "train_s": round(trained.train_s, 1),
        "step_s": round(trained.total_s, 1),
        "wall_s": round(wall_s, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    room_robot_args(parser, "bench_detector")
    parser.add_argument(
        "--detector-model", help="base (the default), yolov8n.yaml (random weights), or a .pt"
    )
    parser.add_argument(
        "--hard-negative-steps", type=int, help="detector.hard_negative_steps (0: none)"
    )
    parser.add_argument(
        "--map50-patience-steps",
        type=int,
        help="detector.map50_patience_steps (0: train to Ultralytics' own plateau)",
    )
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    given = {
        "model": args.detector_model,
        "hard_negative_steps": args.hard_negative_steps,
        "map50_patience_steps": args.map50_patience_steps,
    }
    given = {k: v for k, v in given.items() if v is not None}
    prof = prof | {"detector": prof["detector"] | given}
    work = args.work or work_root(args.profile) / "bench_detector"
    out = results_file(args, "detector")
    results = json.loads(out.read_text()) if out.exists() else {"rooms": {}}
    for robot in args.robots or prof["robots"]:
        for room in args.rooms or prof["rooms"]:
            t0 = time.monotonic()
            row = run_one(room, robot, work, args.seed, prof)
            results["rooms"].setdefault(room, {})[robot] = row
            out.write_text(json.dumps(results, indent=2) + "\n")
            print(f"{room} {robot}: {row} ({time.monotonic() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

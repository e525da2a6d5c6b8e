"""The base detector camservo ships: YOLO trained on the simulator's robots and rooms.

A detector trained from random weights on a few dozen real pictures can end with no
recall at all (issue 28). camservo's detector step starts from this one instead
(`detector.model: base`): its features have seen robots of four shapes (turtlebot2,
husky, pybullet_data's racecar and r2d2) in every room, under drifting light, with
people walking past, sensor noise and JPEG artefacts, from each room's camera.

It renders a random drive per robot and room at 640x480, keeps the frames where at
least half the robot shows (the simulator's truth: these are training labels of a
synthetic set, not of a deployment), writes them as a YOLO folder and trains with
camservo's own detector step (`--images`), then copies the weights to
src/camservo/detect/assets/base_detector.pt:

    .venv/bin/python -m benchmarks.base_detector --profile full

The gain it gives on real pictures is measured by benchmarks/footage.py (real_images,
from_scratch beside it). The tiny profile renders a few frames of two robots in one room
and trains a few steps, writing nothing into the package.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import cv2
import pybullet_data

from benchmarks.common import add_profile_args, results_file, work_root, write_json
from camservo.deployment import open_deployment
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.steps import DetectorInput, train_detector
from camservo.io.recording import Recording
from camservo.sim.config import SimConfig
from camservo.sim.rooms import ROOMS
from camservo.sim.session import record

ASSET = Path(__file__).resolve().parents[1] / "src/camservo/detect/assets/base_detector.pt"
ROBOTS = (
    "turtlebot2",
    "husky",
    str(Path(pybullet_data.getDataPath()) / "racecar" / "racecar.urdf"),
    str(Path(pybullet_data.getDataPath()) / "r2d2.urdf"),
)
MIN_VISIBLE = 0.5
PROFILES = {
    "tiny": {
        "rooms": ("empty_room",),
        "robots": ROBOTS[:2],
        "seconds": 1.0,
        "fps": 4.0,
        "train": {"steps": 4, "crop_px": 64, "min_epoch_crops": 8, "min_val_map50": 0.0},
    },
    "quick": {
        "rooms": tuple(ROOMS),
        "robots": ROBOTS,
        "seconds": 20.0,
        "fps": 2.0,
        "train": {"steps": 600},
    },
    "full": {
        "rooms": tuple(ROOMS),
        "robots": ROBOTS,
        "seconds": 60.0,
        "fps": 2.0,
        # trained to Ultralytics' own plateau, as the shipped weights were, not mAP50's
        "train": {"steps": 2000, "patience_steps": 800, "map50_patience_steps": 0, "crop_px": 160},
    },
}


def render(work: Path, rooms, robots, seconds: float, fps: float) -> tuple[Path, int]:
    """A YOLO folder of the simulator's pictures; the number of pictures in it."""
    folder = work / "pictures"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    n = 0
    for k, (room, robot) in enumerate((r, b) for r in rooms for b in robots):
        config = SimConfig.model_validate(
            {
                "room": room,
                "robot": robot,
                "seed": k,
                "camera": {
                    "fps": fps,
                    "hfov_deg": (50.0, 60.0, 72.0)[k % 3],
                    "noise_std_dn": 2.0 * (k % 4),
                    "jpeg_quality": 40 + 3 * k,
                },
            }
        )
        bag = work / f"rec_{k:02d}"
        shutil.rmtree(bag, ignore_errors=True)
        record(config, seconds, "random", bag)
        with Recording(bag) as rec:
            truths = {t.frame_index: t for t in rec.truths()}
            for frame in rec.iter_frames():
                truth = truths.get(frame.index)
                if truth is None or truth.box is None or truth.visible_fraction < MIN_VISIBLE:
                    continue
                h, w = frame.image_bgr.shape[:2]
                b = truth.box
                name = f"r{k:02d}_{frame.index:05d}"
                cv2.imwrite(str(folder / f"{name}.jpg"), frame.image_bgr)
                (folder / f"{name}.txt").write_text(
                    f"0 {(b.u1 + b.u2) / 2 / w:.6f} {(b.v1 + b.v2) / 2 / h:.6f} "
                    f"{b.width_px / w:.6f} {b.height_px / h:.6f}\n"
                )
                n += 1
        shutil.rmtree(bag)
    return folder, n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--work", type=Path, help="default runs/bench_base_detector")
    parser.add_argument(
        "--keep-pictures", action="store_true", help="train on the pictures of an earlier run"
    )
    args = parser.parse_args(argv)
    settings = PROFILES[args.profile]
    work = args.work or work_root(args.profile) / "bench_base_detector"
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    folder = work / "pictures"
    render_s: float | None = None  # None: the pictures of an earlier run
    if args.keep_pictures and folder.is_dir():
        pictures = len(list(folder.glob("*.jpg")))
    else:
        folder, pictures = render(
            work, settings["rooms"], settings["robots"], settings["seconds"], settings["fps"]
        )
        render_s = round(time.monotonic() - t0, 1)
    deploy = open_deployment(work / "deployment", create=True)
    cfg = DetectorTrainConfig.model_validate({"model": "yolov8n.yaml", **settings["train"]})
    summary = train_detector(deploy, cfg, source=DetectorInput(images=str(folder)))
    if args.profile == "full":
        ASSET.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(summary.weights, ASSET)
    results = {
        "pictures": pictures,
        "rooms": list(settings["rooms"]),
        "robots": [Path(r).stem for r in settings["robots"]],
        "render_s": render_s,
        "train_s": round(summary.train_s, 1),
        "epochs": summary.epochs,
        "crop_px": summary.crop_px,
        "val_map50": round(summary.map50, 4),
        "val_recall": round(summary.recall, 4),
        "weights": str(ASSET.relative_to(ASSET.parents[4]))
        if args.profile == "full"
        else str(summary.weights),
        "settings": json.loads(cfg.model_dump_json()),
        "profile": args.profile,
        "command": f"python -m benchmarks.base_detector --profile {args.profile}"
        + (" --keep-pictures" if render_s is None else ""),
    }
    path = write_json(results_file(args, "base_detector"), results)
    print(f"base detector: {pictures} pictures, val mAP50 {summary.map50:.3f} -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

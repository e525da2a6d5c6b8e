"""How long the default orientation model takes to train on this machine, nothing else running.

Table I's training minutes were measured with other jobs on the cores. This trains the
shipped default (the deployment's `orient` settings, as `camservo train orientation` uses
them: all torch threads, its DataLoader workers) on one room's full 45-minute wander, alone:

    .venv/bin/python benchmarks/orient_train_time.py --room office_1

It times the two parts a first training pays: decoding and cropping every labelled frame
(the crop cache is set aside for this, and put back if anything fails), then the training
itself with the ONNX export and the test pass. Needs the room's recording from
benchmarks/orientation.py --profile full. Writes benchmarks/results/orient_train_time.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
from camservo.deployment import open_deployment
from camservo.orient.config import OrientTrainConfig
from camservo.orient.steps import OrientationLabels, crop_cache, train_orientation_step
from orientation_rows import DEFAULT_MODEL

RESULTS = Path(__file__).parent / "results" / "orient_train_time.json"
RUN_NAME = "timing_default"


def timed_crops(deploy, labels: OrientationLabels, cfg: OrientTrainConfig) -> float:
    """Seconds to decode and crop every labelled frame, with any cache set aside meanwhile."""
    cached = sorted(deploy.orient_dir.glob(f"crops_{cfg.net.crop_px}px_*.npy"))
    aside = [p.rename(p.with_name(p.name + ".aside")) for p in cached]
    try:
        t0 = time.monotonic()
        crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin)
        return time.monotonic() - t0
    finally:
        for p in aside:
            original = p.with_name(p.name.removesuffix(".aside"))
            if original.exists():
                p.unlink()  # the fresh cache replaces it: same frames, same boxes
            else:
                p.rename(original)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--room", default="office_1")
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    args = parser.parse_args()
    deploy = open_deployment(args.work / args.room)
    labels = OrientationLabels.load(deploy.orientation_labels)
    cfg = deploy.load_config().orient  # what `camservo train orientation` trains with
    crop_s = timed_crops(deploy, labels, cfg)
    t0 = time.monotonic()
    metrics = train_orientation_step(deploy, cfg, RUN_NAME, labels)
    step_s = time.monotonic() - t0
    result = {
        "command": f"python benchmarks/orient_train_time.py --room {args.room}",
        "model": DEFAULT_MODEL,
        "room": args.room,
        "machine": {
            "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "dataloader_workers": cfg.workers,
            "processor": platform.processor() or platform.machine(),
        },
        "epochs": cfg.epochs,
        "train_frames": metrics["train_frames"],
        "crop_min": crop_s / 60.0,
        "train_min": metrics["train_min"],
        "train_export_test_min": step_s / 60.0,
        "first_training_min": (crop_s + step_s) / 60.0,
        "test_vs_labels": metrics["test_vs_labels"],
    }
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

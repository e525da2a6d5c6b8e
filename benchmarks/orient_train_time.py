"""How long the default orientation model takes to train on this machine, nothing else running.

Table I's training minutes were measured with other jobs on the cores. This trains the
shipped default (the deployment's `orient` settings, as `camservo train orientation` uses
them: all torch threads, its DataLoader workers) on each room's full 45-minute wander, alone:

    .venv/bin/python -m benchmarks.orient_train_time --rooms office_1 workshop

It times the parts a first training pays: decoding and cropping every labelled frame,
then the training step itself (with frozen blocks: their features of every crop copy
first), the ONNX export and the test pass. The crop and feature caches are set aside
meanwhile, and put back if anything fails. Needs the rooms' recordings from
benchmarks/orientation.py --profile full. Writes benchmarks/results/orient_train_time.json.
The tiny profile trains one epoch of small crops instead, on orientation's tiny wander.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from contextlib import contextmanager
from pathlib import Path

import torch

from benchmarks.common import add_profile_args, orient_rooms, results_file
from benchmarks.orientation_profiles import MODELS
from benchmarks.orientation_rows import DEFAULT_MODEL, FROZEN_MODEL
from camservo.deployment import open_deployment
from camservo.orient.config import OrientTrainConfig
from camservo.orient.steps import OrientationLabels, crop_cache, train_orientation_step

RUN_NAME = "timing_default"
# changes to the deployment's own settings: none but in the smoke run
TINY = {
    "epochs": 1,
    "min_steps": 0,
    "test_minutes": 0.1,
    "batch": 16,
    "workers": 0,
    "net": {"crop_px": 48},
}
PROFILES = {"full": {}, "quick": {}, "tiny": TINY}


@contextmanager
def caches_aside(deploy, cfg: OrientTrainConfig):
    """The crop and feature caches out of the way; back afterwards unless made afresh."""
    cached = sorted(deploy.orient_dir.glob(f"crops_{cfg.net.crop_px}px_*.npy"))
    cached += sorted(deploy.orient_dir.glob("features_*.npz"))
    aside = [p.rename(p.with_name(p.name + ".aside")) for p in cached]
    try:
        yield
    finally:
        for p in aside:
            original = p.with_name(p.name.removesuffix(".aside"))
            if original.exists():
                p.unlink()  # the fresh cache replaces it: same inputs, same contents
            else:
                p.rename(original)


def time_room(deploy, cfg: OrientTrainConfig) -> dict:
    labels = OrientationLabels.load(deploy.orientation_labels)
    with caches_aside(deploy, cfg):
        t0 = time.monotonic()
        crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin)
        crop_s = time.monotonic() - t0
        metrics = train_orientation_step(deploy, cfg, RUN_NAME, labels)
        step_s = time.monotonic() - crop_s - t0
    return {
        "train_frames": metrics["train_frames"],
        "best_epoch": metrics["best_epoch"],
        "crop_min": crop_s / 60.0,
        "train_min": metrics["train_min"],
        "train_export_test_min": step_s / 60.0,
        "first_training_min": (crop_s + step_s) / 60.0,
        "test_vs_labels": metrics["test_vs_labels"],
    }


def train_config(deploy, profile: str, frozen: bool) -> OrientTrainConfig:
    """What `camservo train orientation` trains with (in the smoke run: one small epoch);
    frozen: with Table I's frozen-block row's settings on top."""
    cfg = deploy.load_config().orient
    if frozen:
        spec = {k: MODELS[FROZEN_MODEL][k] for k in ("frozen_blocks", "epochs", "patience")}
        cfg = OrientTrainConfig.model_validate(cfg.model_dump() | spec)
    over = PROFILES[profile]
    if not over:
        return cfg
    net = cfg.net.model_dump() | over.get("net", {})
    return OrientTrainConfig.model_validate(cfg.model_dump() | over | {"net": net})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--rooms", nargs="+", default=["office_1"])
    parser.add_argument(
        "--frozen", action="store_true", help="the frozen-block option instead of the default"
    )
    parser.add_argument(
        "--orient-work", "--work", type=Path, help="default: runs/bench_orient/PROFILE"
    )
    args = parser.parse_args(argv)
    out = results_file(args, "orient_train_time")
    model = FROZEN_MODEL if args.frozen else DEFAULT_MODEL
    result = json.loads(out.read_text()) if out.exists() else {}
    models = result.get("models", {})
    rooms = models.get(model, {}).get("rooms", {})
    for room, root in zip(args.rooms, orient_rooms(args, args.rooms), strict=True):
        deploy = open_deployment(root)
        cfg = train_config(deploy, args.profile, args.frozen)
        rooms[room] = time_room(deploy, cfg)
        models[model] = {"settings": cfg.model_dump(exclude={"net"}), "rooms": rooms}
        result = {
            "command": "python -m benchmarks.orient_train_time --rooms ROOM ... [--frozen]",
            "machine": {
                "cpu_count": os.cpu_count(),
                "torch_threads": torch.get_num_threads(),
                "dataloader_workers": cfg.workers,
                "processor": platform.processor() or platform.machine(),
            },
            "models": models,
        }
        out.write_text(json.dumps(result, indent=1) + "\n")  # after every room
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

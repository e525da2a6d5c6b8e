"""The paper's Table I in the simulator: six orientation models, full and scarce data.

Per room (turtlebot2, 640x480): a deployment with a trained detector (reused from
benchmarks/detector.py's work folder when there, else made), a geofenced wander recorded
at --fps on the detector alone, box-to-box labels, then each model trained on the full
data and on the first 5 minutes ("scarce"), and scored on the last 5 minutes against the
labels (the paper's metric) and against the true heading. Everything is cached: a rerun
does only what is missing (recordings, rows), so the run can be spread over sessions.

    .venv/bin/python benchmarks/orientation.py --profile quick   # 2 rooms, 15 min, 3 models
    .venv/bin/python benchmarks/orientation.py --profile full    # 5 rooms, 45 min, 6 models

Writes benchmarks/results/orientation_table.{md,csv} and orientation.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

import numpy as np
from torch.utils.data import DataLoader

from camservo.deployment import DeploymentConfig, open_deployment
from camservo.io.recording import Recording
from camservo.orient.config import OrientNetConfig, OrientTrainConfig
from camservo.orient.estimator import load_checkpoint
from camservo.orient.metrics import error_summary
from camservo.orient.splits import time_splits
from camservo.orient.steps import (
    OrientationLabels,
    crop_cache,
    label_orientation,
    train_orientation_step,
)
from camservo.orient.train import CropDataset, plain_transform, predict
from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.rooms import get_room
from camservo.sim.wander_sim import wander_in_sim

RESULTS = Path(__file__).parent / "results"
MODELS = {
    "Pure Regression": {"head": "regression", "pooling": "avg", "fc_layers": 1},
    "Avg Pool - 1 FC": {"head": "bins", "pooling": "avg", "fc_layers": 1},
    "Max Pool - 1 FC": {"head": "bins", "pooling": "max", "fc_layers": 1},
    "Avg Pool - 5 FC": {"head": "bins", "pooling": "avg", "fc_layers": 5},
    "Max Pool - 5 FC": {"head": "bins", "pooling": "max", "fc_layers": 5},
    "(sin, cos)": {"head": "sincos", "pooling": "avg", "fc_layers": 1},
}
DEFAULT_MODEL = "Avg Pool - 1 FC"
PROFILES = {
    "quick": {
        "rooms": ["office_1", "empty_room"],
        "minutes": 15.0,
        "models": ["Pure Regression", "Avg Pool - 1 FC", "(sin, cos)"],
    },
    "full": {
        "rooms": ["office_1", "workshop", "meeting_room", "empty_room", "office_2"],
        "minutes": 45.0,
        "models": list(MODELS),
    },
}
# The paper's Table I: median degrees and training minutes, full (top) and scarce (bottom).
PAPER = {
    "full": {
        "Pure Regression": [5.70, 5.70, 8.03, 4.83, 4.83],
        "Avg Pool - 1 FC": [2.77, 2.90, 2.76, 2.16, 2.43],
        "Max Pool - 1 FC": [3.25, 3.36, 3.21, 2.52, 2.78],
        "Avg Pool - 5 FC": [2.87, 3.08, 2.95, 2.77, 2.73],
        "Max Pool - 5 FC": [2.67, 2.57, 3.36, 2.67, 2.74],
    },
    "scarce": {
        "Pure Regression": [11.18, 21.04, 14.02, 11.68, 12.59],
        "Avg Pool - 1 FC": [6.41, 9.84, 9.75, 5.91, 7.60],
        "Max Pool - 1 FC": [7.41, 29.34, 18.11, 5.85, 8.63],
        "Avg Pool - 5 FC": [5.88, 9.40, 11.59, 5.14, 4.94],
        "Max Pool - 5 FC": [5.98, 7.43, 7.98, 4.92, 6.86],
    },
}
PAPER_ROOMS = ["office_1", "workshop", "meeting_room", "empty_room", "office_2"]


def room_deployment(room: str, work: Path, detector_work: Path, fps: float):
    """A deployment with a trained detector and spin calibration for the room."""
    deploy = open_deployment(work / room, create=True)
    source = detector_work / f"{room}_turtlebot2"
    if not (deploy.detector_dir / "detector.onnx").exists():
        if not (source / "detector" / "detector.onnx").exists():
            raise SystemExit(f"no trained detector for {room}: run benchmarks/detector.py first")
        shutil.copytree(source / "spin", deploy.root / "spin", dirs_exist_ok=True)
        shutil.copytree(
            source / "detector",
            deploy.detector_dir,
            dirs_exist_ok=True,
            ignore=shutil.ignore_patterns("dataset", "train"),
        )
    sim = SimConfig(room=room, camera=CameraConfig(width_px=640, height_px=480, fps=fps))
    deploy.save_config(DeploymentConfig(sim=sim))
    return deploy


def wander_stats(deploy) -> dict[str, float]:
    """Ground-truth check of the wander: distance outside the drawn area, longest blind run."""
    room = get_room(deploy.load_config().sim.room)
    with Recording(deploy.wander_recording) as rec:
        truths, detections = rec.truths(), rec.detections()
        times = rec.times_s
    x_lo, y_lo, x_hi, y_hi = room.drive_area
    xy = np.array([(t.x_m, t.y_m) for t in truths])
    outside = np.maximum.reduce(
        [x_lo - xy[:, 0], xy[:, 0] - x_hi, y_lo - xy[:, 1], xy[:, 1] - y_hi, np.zeros(len(xy))]
    )
    blind, longest, start = False, 0.0, 0.0
    for t, (_, box, _) in zip(times, detections, strict=True):
        if box is None and not blind:
            blind, start = True, t
        elif box is not None and blind:
            blind, longest = False, max(longest, t - start)
    return {
        "max_outside_m": float(outside.max()),
        "max_blind_s": float(longest),
        "minutes": float(times[-1] - times[0]) / 60.0,
    }


def score_vs_truth(deploy, metrics: dict, cfg: OrientTrainConfig) -> dict[str, float]:
    labels = OrientationLabels.load(deploy.orientation_labels)
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])[labels.labelled]
    crops = crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin)
    phi = labels.phi_rad[labels.labelled]
    splits = time_splits(
        labels.times_s[labels.labelled], cfg.test_minutes, cfg.val_share, cfg.scarce_minutes
    )
    loader = DataLoader(
        CropDataset(crops[splits.test], phi[splits.test], plain_transform()), batch_size=128
    )
    return error_summary(
        predict(load_checkpoint(Path(metrics["checkpoint"])), loader), true_phi[splits.test]
    )


def write_tables(rows: dict, rooms: list[str], models: list[str], command: str) -> None:
    with (RESULTS / "orientation_table.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "data",
                "model",
                "room",
                "median_deg_labels",
                "median_deg_true",
                "p90_deg_true",
                "flip_rate",
                "train_min",
                "paper_median_deg",
            ]
        )
        for key, r in sorted(rows.items()):
            data, model, room = key.split("|")
            paper = PAPER.get(data, {}).get(model)
            w.writerow(
                [
                    data,
                    model,
                    room,
                    r["median_deg_labels"],
                    r["median_deg_true"],
                    r["p90_deg_true"],
                    r["flip_rate"],
                    r["train_min"],
                    paper[PAPER_ROOMS.index(room)] if paper else "",
                ]
            )
    lines = [
        f"Made by `{command}`. Cells: median error against the box-to-box labels / against the "
        "true heading (degrees), training minutes on 2 CPU cores, and the paper's median in "
        "brackets.",
        "",
    ]
    for data in ("full", "scarce"):
        lines += [
            f"**{data}**",
            "",
            "| model | " + " | ".join(rooms) + " |",
            "|---" * (len(rooms) + 1) + "|",
        ]
        for model in models:
            cells = []
            for room in rooms:
                r = rows.get(f"{data}|{model}|{room}")
                paper = PAPER.get(data, {}).get(model)
                p = f" ({paper[PAPER_ROOMS.index(room)]:.2f})" if paper else ""
                cells.append(
                    f"{r['median_deg_labels']:.2f} / {r['median_deg_true']:.2f}, "
                    f"{r['train_min']:.1f} min{p}"
                    if r
                    else "not run"
                )
            lines.append(f"| {model} | " + " | ".join(cells) + " |")
        lines.append("")
    (RESULTS / "orientation_table.md").write_text("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=list(PROFILES), default="quick")
    parser.add_argument(
        "--fps", type=float, default=5.0, help="camera rate of the wander recordings"
    )
    parser.add_argument("--epochs", type=int, default=None)
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient"))
    parser.add_argument("--detector-work", type=Path, default=Path("runs/bench_detector"))
    args = parser.parse_args()
    prof = PROFILES[args.profile]
    state_path = args.work / f"rows_{args.profile}.json"
    state = (
        json.loads(state_path.read_text()) if state_path.exists() else {"rows": {}, "wander": {}}
    )
    command = f"python benchmarks/orientation.py --profile {args.profile} --fps {args.fps:g}"
    for room in prof["rooms"]:
        deploy = room_deployment(room, args.work, args.detector_work, args.fps)
        if not deploy.wander_recording.exists():
            wander_in_sim(deploy, prof["minutes"])
        state["wander"][room] = wander_stats(deploy)
        label_orientation(deploy, deploy.load_config().orient_labels)
        for data in ("full", "scarce"):
            for model in prof["models"]:
                key = f"{data}|{model}|{room}"
                if key in state["rows"]:
                    continue
                base = OrientTrainConfig()
                cfg = base.model_copy(
                    update={
                        "net": OrientNetConfig(**{**base.net.model_dump(), **MODELS[model]}),
                        "scarce_minutes": 5.0 if data == "scarce" else None,
                        "epochs": args.epochs or base.epochs,
                    }
                )
                name = (
                    f"{data}_{model}".replace(" ", "")
                    .replace("(", "")
                    .replace(")", "")
                    .replace(",", "_")
                )
                metrics = train_orientation_step(deploy, cfg, name)
                truth = score_vs_truth(deploy, metrics, cfg)
                state["rows"][key] = {
                    "median_deg_labels": metrics["test_vs_labels"]["median_deg"],
                    "median_deg_true": truth["median_deg"],
                    "p90_deg_true": truth["p90_deg"],
                    "flip_rate": truth["flip_rate"],
                    "train_min": metrics["train_min"],
                }
                state_path.parent.mkdir(parents=True, exist_ok=True)
                state_path.write_text(json.dumps(state, indent=1))
                write_tables(state["rows"], prof["rooms"], prof["models"], command)
                print(key, state["rows"][key], flush=True)
    default = {
        room: {data: state["rows"][f"{data}|{DEFAULT_MODEL}|{room}"] for data in ("full", "scarce")}
        for room in prof["rooms"]
    }
    worst = {
        "max_outside_m": max(w["max_outside_m"] for w in state["wander"].values()),
        "max_blind_s": max(w["max_blind_s"] for w in state["wander"].values()),
        "minutes": min(w["minutes"] for w in state["wander"].values()),
    }
    summary = {
        "default_model": DEFAULT_MODEL,
        "profile": args.profile,
        "rooms": default,
        "wander": worst,
    }
    (RESULTS / "orientation.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_tables(state["rows"], prof["rooms"], prof["models"], command)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

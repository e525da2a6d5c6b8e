"""The paper's Table I in the simulator: orientation models on full and scarce data.

Per room (turtlebot2, 640x480): a deployment with a trained detector (reused from
benchmarks/detector.py's work folder), a geofenced wander recorded at --fps on the
detector alone, box-to-box labels, then each model trained on the full data and on the
first minutes ("scarce"), and scored on the last minutes against the labels (the paper's
metric) and against the true heading. Rooms run in parallel processes (--jobs), one
torch thread each. Everything is cached per room: a rerun does only what is missing
(recordings, rows), so the run can be spread over sessions; a work folder that is
gone takes its rows back from the results files, and keeps them while a new
recording labels the same number of frames (the lockstep wander is seeded). The rows
(MODELS): the paper's five models, a (sin, cos) baseline plain and mirrored, the shipped
default (mirrored) and three variants of it tried on the workshop's misses.

    .venv/bin/python -m benchmarks.orientation --profile quick   # 2 rooms, 8 min, 3 models
    .venv/bin/python -m benchmarks.orientation --profile full    # 5 rooms, 45 min, 11 rows
    .venv/bin/python -m benchmarks.orientation --profile quick --report-only  # tables only
    .venv/bin/python -m benchmarks.orientation --profile tiny    # a smoke run, 320x240

Writes benchmarks/results/orientation_table[_quick].{md,csv} and orientation[_quick].json
(the tiny profile: runs/bench-tiny/results/..._tiny).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from benchmarks.common import (
    add_profile_args,
    copy_spins_and_detector,
    results_dir,
    suffix_of,
    work_root,
)
from benchmarks.orientation_profiles import CAMERA, MODELS, PROFILES, run_name
from benchmarks.orientation_report import summary, write_tables
from benchmarks.orientation_rows import room_state, save_state, set_aside_other_recordings_rows
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.detect.steps import WINDOW_ONNX_FILE, export_window_model
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig, OrientNetConfig, OrientTrainConfig
from camservo.orient.steps import (
    label_orientation,
    read_wander_track,
    train_orientation_step,
)
from camservo.sim.rooms import get_room
from camservo.sim.scoring import score_vs_truth

ROBOT_SIZE_M = 0.35  # the turtlebot2's Kobuki base


def room_deployment(room: str, work: Path, detector_work: Path, fps: float, prof: dict):
    """A deployment with a trained detector and spin calibration for the room."""
    deploy = open_deployment(work / room, create=True)
    source = detector_work / f"{room}_turtlebot2"
    if not (deploy.detector_dir / "detector.onnx").exists():
        if not (source / "detector" / "detector.onnx").exists():
            raise SystemExit(f"no trained detector for {room}: run benchmarks.detector first")
        copy_spins_and_detector(source, deploy)
    camera = prof.get("camera", CAMERA) | {"fps": fps}
    over = prof.get("deployment", {}) | {"sim": {"room": room, "camera": camera}}
    deploy.save_config(DeploymentConfig.model_validate(over))
    if not (deploy.detector_dir / WINDOW_ONNX_FILE).exists():
        export_window_model(deploy)
    return deploy


def wander_stats(deploy) -> dict[str, float]:
    """Ground truth on the wander: how far outside the drawn area, how long driven blind."""
    cfg = deploy.load_config()
    room = get_room(cfg.sim.room)
    with Recording(deploy.wander_recording) as rec:
        truths, detections, commands = rec.truths(), rec.detections(), rec.commands()
        times = rec.times_s
    x_lo, y_lo, x_hi, y_hi = room.drive_area
    xy = np.array([(t.x_m, t.y_m) for t in truths])
    outside = np.maximum.reduce(
        [x_lo - xy[:, 0], xy[:, 0] - x_hi, y_lo - xy[:, 1], xy[:, 1] - y_hi, np.zeros(len(xy))]
    )
    # Longest time since the last detection at which a moving command was still in force.
    cmd_t = np.array([t for t, _ in commands])
    moving = np.array([not tw.is_zero for _, tw in commands])
    last_seen, blind_driving = times[0], 0.0
    for t, (_, box, _) in zip(times, detections, strict=True):
        if box is not None:
            last_seen = t
            continue
        k = np.searchsorted(cmd_t, t, side="right") - 1
        if k >= 0 and moving[k]:
            blind_driving = max(blind_driving, t - last_seen)
    return {
        "max_outside_m": float(outside.max()),
        "robot_size_m": ROBOT_SIZE_M,
        "max_blind_driving_s": float(blind_driving),
        "blind_timeout_s": cfg.wander.blind_timeout_s,
        "detected_share": float(np.mean([box is not None for _, box, _ in detections])),
        "minutes": float(times[-1] - times[0]) / 60.0,
    }


def model_config(prof: dict, model: str, data: str, workers: int) -> OrientTrainConfig:
    """The row's settings: the shipped defaults, the profile's, then the row's own.

    A row that trains the whole network takes the profile's epochs and min_steps; one
    with frozen blocks its own epochs and early stop, or the profile's `frozen_train`
    (the tiny smoke run)."""
    base = OrientTrainConfig()
    spec = {k: v for k, v in MODELS[model].items() if k != "labels"}
    net = {k: v for k, v in spec.items() if k in OrientNetConfig.model_fields}
    # The paper's rows train without mirroring; any other key is a training setting.
    train = {"mirror": False, **{k: v for k, v in spec.items() if k not in net}}
    prof_train = dict(prof.get("train", {}))  # the profile's own settings (tiny)
    prof_net = prof_train.pop("net", {})
    frozen = train.get("frozen_blocks", base.frozen_blocks) is not None
    if frozen:
        steps = prof.get("frozen_train", {})
    else:
        steps = {"epochs": prof["epochs"][data], "min_steps": prof["min_steps"]}
    return OrientTrainConfig.model_validate(  # validated: a mistyped key fails here
        {
            **base.model_dump(),
            "net": {**base.net.model_dump(), **prof_net, **net},
            **prof_train,
            **train,
            **steps,
            "test_minutes": prof["test_minutes"],
            "scarce_minutes": prof["scarce_minutes"] if data == "scarce" else None,
            "workers": workers,
        }
    )


def row_label_config(base: OrientLabelConfig, model: str) -> OrientLabelConfig | None:
    """The row's own label settings, where its MODELS entry changes them; else None."""
    if "labels" not in MODELS[model]:
        return None
    return OrientLabelConfig.model_validate(base.model_dump() | MODELS[model]["labels"])


def checkpoint_of(deploy, data: str, model: str) -> Path:
    """The checkpoint this benchmark trained for the row; a one-line exit if there is none."""
    path = deploy.orient_dir / run_name(data, model) / "orientation.pt"
    if not path.is_file():
        raise SystemExit(f"{data}|{model} is not trained in {deploy.root}: run orientation")
    return path


def wander_step(deploy, minutes: float) -> None:
    """The wander step in the simulator on the deployment's detector; the simulated
    operator draws the geofence."""
    from camservo.deploy.devices import open_devices
    from camservo.wander.step import wander

    cfg = deploy.load_config()
    with open_devices(cfg) as devices:
        wander(deploy, devices, cfg.wander.model_copy(update={"minutes": minutes}))


def run_room(room: str, prof: dict, models: list[str], args: argparse.Namespace) -> dict:
    """Record, label, train and score one room; its state file makes it resumable."""
    import torch

    torch.set_num_threads(args.threads)
    work = args.work / args.profile
    deploy = room_deployment(room, work, args.detector_work, args.fps, prof)
    state_path = deploy.root / "rows.json"
    state = room_state(state_path, room, args.profile, args.results)
    if not deploy.wander_recording.exists():
        t0 = time.monotonic()
        wander_step(deploy, prof["minutes"])
        state["wander_wall_s"] = time.monotonic() - t0
    state["wander"] = wander_stats(deploy)
    label_cfg = deploy.load_config().orient_labels
    track = read_wander_track(deploy)  # once, for the labels and any row's own labels
    labels = label_orientation(deploy, label_cfg, track)
    set_aside_other_recordings_rows(state, int(labels.labelled.size), room)
    save_state(state_path, state)
    for data in args.data:
        for model in models:
            key = f"{data}|{model}"
            if key in state["rows"]:
                continue
            cfg = model_config(prof, model, data, args.workers)
            own = row_label_config(label_cfg, model)
            row_labels = labels if own is None else track.labels(own)
            metrics = train_orientation_step(deploy, cfg, run_name(data, model), row_labels)
            truth = score_vs_truth(deploy, metrics, cfg, row_labels)
            labels_err = metrics["test_vs_labels"]
            state["rows"][key] = {
                "median_deg_labels": labels_err["median_deg"],
                "p90_deg_labels": labels_err["p90_deg"],
                "flip_rate_labels": labels_err["flip_rate"],
                "median_deg_true": truth["median_deg"],
                "p90_deg_true": truth["p90_deg"],
                "flip_rate_true": truth["flip_rate"],
                "train_min": metrics["train_min"],
                "train_frames": metrics["train_frames"],
                "test_frames": metrics["test_frames"],
                "best_epoch": metrics["best_epoch"],
            }
            save_state(state_path, state)
            print(room, key, json.dumps(state["rows"][key]), flush=True)
    return save_state(state_path, state)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser, default="quick")
    parser.add_argument("--rooms", nargs="+", help="a subset of the profile's rooms")
    parser.add_argument("--models", nargs="+", help="a subset of the profile's models")
    parser.add_argument("--fps", type=float, default=5.0, help="camera rate of the wanders")
    parser.add_argument(
        "--data",
        nargs="+",
        choices=["full", "scarce"],
        default=["full", "scarce"],
        help="which training sets (two processes may split a room's)",
    )
    parser.add_argument("--jobs", type=int, default=2, help="rooms in parallel")
    parser.add_argument("--threads", type=int, default=1, help="torch threads per room")
    parser.add_argument("--workers", type=int, help="DataLoader workers per room (full: 1)")
    parser.add_argument("--work", type=Path, help="default: runs/bench_orient")
    parser.add_argument("--detector-work", type=Path, help="default: runs/bench_detector")
    parser.add_argument(
        "--report-only", action="store_true", help="rewrite the tables from the cached rows"
    )
    args = parser.parse_args(argv)
    args.results = results_dir(args)
    if args.workers is None:
        args.workers = PROFILES[args.profile]["workers"]
    args.work = args.work or work_root(args.profile) / "bench_orient"
    args.detector_work = args.detector_work or work_root(args.profile) / "bench_detector"
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    prof = PROFILES[args.profile]
    rooms = args.rooms or prof["rooms"]
    models = args.models or prof["models"]
    for name in [*rooms, *models]:
        if name not in prof["rooms"] and name not in MODELS:
            raise SystemExit(f"unknown room or model {name!r}")
    suffix = suffix_of(args.profile)
    out = args.results / f"orientation{suffix}.json"
    if not args.report_only:
        t0 = time.monotonic()
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(run_room, room, prof, models, args) for room in rooms]
            for f in futures:
                f.result()
        wall_s = time.monotonic() - t0
    else:  # the wall time is the last run's that did the work
        wall_s = json.loads(out.read_text()).get("wall_s_this_run") if out.exists() else None
    states = {}
    for room in prof["rooms"]:
        rows_file = args.work / args.profile / room / "rows.json"
        state = room_state(rows_file, room, args.profile, args.results)
        if state.get("wander") is not None:
            states[room] = state
    command = f"python -m benchmarks.orientation --profile {args.profile} --fps {args.fps:g}"
    write_tables(states, prof, suffix, command, args.results)
    result = summary(states, prof, args.profile) | {"wall_s_this_run": wall_s}
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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
(MODELS): the paper's five models, a (sin, cos) baseline, the shipped default (mirrored)
and three variants of it tried on the workshop's misses.

    .venv/bin/python benchmarks/orientation.py --profile quick   # 2 rooms, 8 min, 3 models
    .venv/bin/python benchmarks/orientation.py --profile full    # 5 rooms, 45 min, 10 rows
    .venv/bin/python benchmarks/orientation.py --profile quick --report-only  # tables only

Writes benchmarks/results/orientation_table[_quick].{md,csv} and orientation[_quick].json.
"""

from __future__ import annotations

import argparse
import csv
import fcntl
import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from torch.utils.data import DataLoader

from camservo.deployment import DeploymentConfig, open_deployment
from camservo.detect.steps import WINDOW_ONNX_FILE, export_window_model
from camservo.io.recording import Recording
from camservo.orient.config import OrientNetConfig, OrientTrainConfig
from camservo.orient.estimator import load_checkpoint
from camservo.orient.metrics import error_summary
from camservo.orient.splits import time_splits
from camservo.orient.steps import (
    OrientationLabels,
    crop_cache,
    label_orientation,
    read_wander_track,
    train_orientation_step,
)
from camservo.orient.train import CropDataset, plain_transform, predict_with_confidence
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
    # Not in the paper: its augmentations plus left-right mirrored crops and headings (the
    # shipped default). The rows above are the paper's: no mirroring.
    "Avg Pool - 1 FC, mirrored": {"head": "bins", "pooling": "avg", "fc_layers": 1, "mirror": True},
    # Labels only where the box kept its size within 20 % (orient_labels.max_size_ratio).
    "Avg Pool - 1 FC, mirrored, size-checked labels": {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "labels": {"max_size_ratio": 1.2},
    },
    # Labels over 1.5 s instead of 1 s: closer to the truth in all five rooms
    # (benchmarks/orient_labels.py), for a tenth fewer labelled frames in four of them.
    "Avg Pool - 1 FC, mirrored, 1.5 s labels": {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "labels": {"interval_s": 1.5},
    },
    # Crops shifted and scaled as a detector's box errs, and partly hidden under noise as
    # a passer-by hides the robot: the workshop's misses (benchmarks/orient_confidence.py).
    "Avg Pool - 1 FC, mirrored, box jitter and erasing": {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "box_jitter": 0.15,
        "erase_p": 0.5,
    },
}
DEFAULT_MODEL = "Avg Pool - 1 FC, mirrored"  # the shipped OrientTrainConfig
ROBOT_SIZE_M = 0.35  # the turtlebot2's Kobuki base
# The full 40 minutes give ~220 batches of 32 an epoch, the scarce 5 minutes ~28: with
# min_steps the scarce runs get more epochs, for a comparable number of steps.
PROFILES = {
    "quick": {
        "rooms": ["office_1", "empty_room"],
        "minutes": 8.0,
        "test_minutes": 2.0,
        "scarce_minutes": 3.0,
        "epochs": {"full": 3, "scarce": 3},
        "min_steps": 150,
        "models": ["Pure Regression", "Avg Pool - 1 FC", "(sin, cos)"],
        "timing": "one thread each, rooms two at a time",
    },
    "full": {
        "rooms": ["office_1", "workshop", "meeting_room", "empty_room", "office_2"],
        "minutes": 45.0,
        "test_minutes": 5.0,
        "scarce_minutes": 5.0,
        "epochs": {"full": 6, "scarce": 6},
        "min_steps": 800,
        "models": list(MODELS),
        "timing": "one thread each, with one to three other jobs: not a clean timing",
    },
}
DATA = ("full", "scarce")
BARS = {"full_labels_deg": 2.5, "scarce_labels_deg": 6.0, "true_deg": 3.5, "flip_rate": 0.01}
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


@dataclass(frozen=True)
class HeldOutEstimates:
    """A model's estimates on the test minutes' labelled frames, with what they are scored on."""

    crops_bgr: np.ndarray
    boxes_xyxy_px: np.ndarray
    phi_hat_rad: np.ndarray
    confidence: np.ndarray
    label_phi_rad: np.ndarray
    true_phi_rad: np.ndarray


def held_out_estimates(
    deploy, checkpoint: Path, cfg: OrientTrainConfig, labels: OrientationLabels
) -> HeldOutEstimates:
    """Run the checkpoint on the test split that cfg's splits give the labelled frames."""
    idx = labels.labelled
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])[idx]
    crops = crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin)
    phi = labels.phi_rad[idx]
    test = time_splits(
        labels.times_s[idx], cfg.test_minutes, cfg.val_share, cfg.scarce_minutes
    ).test
    loader = DataLoader(CropDataset(crops[test], phi[test], plain_transform()), batch_size=128)
    phi_hat, confidence = predict_with_confidence(load_checkpoint(checkpoint), loader)
    return HeldOutEstimates(
        crops[test], labels.boxes_xyxy_px[idx][test], phi_hat, confidence, phi[test], true_phi[test]
    )


def score_vs_truth(
    deploy, metrics: dict, cfg: OrientTrainConfig, labels: OrientationLabels
) -> dict[str, float]:
    t = held_out_estimates(deploy, Path(metrics["checkpoint"]), cfg, labels)
    return error_summary(t.phi_hat_rad, t.true_phi_rad)


def model_config(prof: dict, model: str, data: str, workers: int) -> OrientTrainConfig:
    base = OrientTrainConfig()
    spec = {k: v for k, v in MODELS[model].items() if k != "labels"}
    net = {k: v for k, v in spec.items() if k in OrientNetConfig.model_fields}
    # The paper's rows train without mirroring; any other key is a training setting.
    train = {"mirror": False, **{k: v for k, v in spec.items() if k not in net}}
    return OrientTrainConfig.model_validate(  # validated: a mistyped key fails here
        {
            **base.model_dump(),
            "net": {**base.net.model_dump(), **net},
            **train,
            "test_minutes": prof["test_minutes"],
            "scarce_minutes": prof["scarce_minutes"] if data == "scarce" else None,
            "epochs": prof["epochs"][data],
            "min_steps": prof["min_steps"],
            "workers": workers,
        }
    )


def run_name(data: str, model: str) -> str:
    return "".join(c for c in f"{data}_{model}" if c.isalnum() or c == "_")


def checkpoint_of(deploy, data: str, model: str) -> Path:
    """The checkpoint this benchmark trained for the row; a one-line exit if there is none."""
    path = deploy.orient_dir / run_name(data, model) / "orientation.pt"
    if not path.is_file():
        raise SystemExit(f"{data}|{model} is not trained in {deploy.root}: run orientation.py")
    return path


def run_room(room: str, prof: dict, models: list[str], args: argparse.Namespace) -> dict:
    """Record, label, train and score one room; its state file makes it resumable."""
    import torch

    torch.set_num_threads(args.threads)
    deploy = room_deployment(room, args.work / args.profile, args.detector_work, args.fps)
    state_path = deploy.root / "rows.json"
    state = room_state(state_path, room, args.profile)
    if not deploy.wander_recording.exists():
        t0 = time.monotonic()
        wander_in_sim(deploy, prof["minutes"])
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
            row_labels = labels
            if "labels" in MODELS[model]:
                row_labels = track.labels(label_cfg.model_copy(update=MODELS[model]["labels"]))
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


def room_state(path: Path, room: str, profile: str) -> dict:
    """The room's cached state; where the work folder lost it, the committed results' rows."""
    if path.exists():
        return json.loads(path.read_text())
    return committed_state(room, profile) or {"rows": {}}


def committed_state(room: str, profile: str) -> dict | None:
    """The room's rows and wander figures as the results files last gave them.

    Work folders do not outlive a machine; the results do. A rerun keeps these rows only
    while its labels count the same frames (set_aside_other_recordings_rows).
    """
    summary_path = RESULTS / f"orientation{suffix_of(profile)}.json"
    table_path = RESULTS / f"orientation_table{suffix_of(profile)}.csv"
    if not summary_path.exists() or not table_path.exists():
        return None
    room_summary = json.loads(summary_path.read_text()).get("rooms", {}).get(room)
    if room_summary is None:
        return None
    labelled = room_summary["labelled_frames"]
    by_recording: dict[int, dict] = {}  # labelled frames -> rows trained on that recording
    with table_path.open(newline="") as f:
        for r in csv.DictReader(f):
            if r["room"] != room:
                continue
            n = int(r["labelled_frames"]) if r.get("labelled_frames") else labelled
            row = {k: float(r[k]) for k in ROW_KEYS} | {
                k: int(r[k]) for k in COUNT_KEYS if r.get(k)
            }
            by_recording.setdefault(n, {})[f"{r['data']}|{r['model']}"] = row
    for data in DATA:  # the summary keeps the default rows whole
        row = dict(room_summary.get(f"default_{data}") or {})
        if row:
            n = row.pop("labelled_frames", labelled)
            by_recording.setdefault(n, {})[f"{data}|{DEFAULT_MODEL}"] = row
    earlier = [{"labelled_frames": n, "rows": rows} for n, rows in by_recording.items()]
    keys = ("wander", "wander_wall_s", "labelled_frames")
    return {
        "rows": by_recording.get(labelled, {}),
        "earlier_rows": [e for e in earlier if e["labelled_frames"] != labelled],
        "from_results": True,
    } | {k: room_summary[k] for k in keys}


def find_row(state: dict, key: str) -> dict | None:
    """The row trained on this recording, else on the latest earlier one that has it.

    A row from an earlier recording carries that recording's labelled_frames.
    """
    if key in state["rows"]:
        return state["rows"][key]
    for earlier in reversed(state.get("earlier_rows", [])):
        if key in earlier["rows"]:
            return earlier["rows"][key] | {"labelled_frames": earlier["labelled_frames"]}
    return None


def all_rows(state: dict) -> list[tuple[str, dict, int]]:
    """Every row of the room, this recording's and earlier ones', with its labelled frames."""
    rows = [(k, r, state["labelled_frames"]) for k, r in sorted(state["rows"].items())]
    for earlier in state.get("earlier_rows", []):
        n = earlier["labelled_frames"]
        rows += [(k, r, n) for k, r in sorted(earlier["rows"].items())]
    return rows


def set_aside_other_recordings_rows(state: dict, labelled_frames: int, room: str) -> None:
    """Rows trained on another recording (or other labels) are not this table's: keep them apart.

    The labelled-frame count stands for the recording: a lockstep rerun with the same
    detector and label settings counts the same frames.
    """
    before = state.get("labelled_frames")
    if before is not None and before != labelled_frames and state["rows"]:
        print(
            f"{room}: {labelled_frames} labelled frames, not {before}: its "
            f"{len(state['rows'])} earlier rows are kept under 'earlier_rows', not shown",
            flush=True,
        )
        state.setdefault("earlier_rows", []).append(
            {"labelled_frames": before, "rows": state["rows"]}
        )
        state["rows"] = {}
    state["labelled_frames"] = labelled_frames


def suffix_of(profile: str) -> str:
    return "" if profile == "full" else f"_{profile}"


def save_state(path: Path, state: dict) -> dict:
    """Write a room's state, keeping rows that another process (--data) wrote meanwhile."""
    with path.with_name(path.name + ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # read, merge and write as one step
        on_disk = json.loads(path.read_text()) if path.exists() else {}
        if on_disk.get("labelled_frames") == state.get("labelled_frames"):
            state["rows"] = on_disk.get("rows", {}) | state["rows"]
        partial = path.with_name(path.name + ".partial")
        partial.write_text(json.dumps(state, indent=1))
        partial.replace(path)
    return state


def paper_median(data: str, model: str, room: str) -> float | None:
    paper = PAPER.get(data, {}).get(model)
    return paper[PAPER_ROOMS.index(room)] if paper else None


ROW_KEYS = [
    "median_deg_labels",
    "p90_deg_labels",
    "flip_rate_labels",
    "median_deg_true",
    "p90_deg_true",
    "flip_rate_true",
    "train_min",
]
COUNT_KEYS = ["train_frames", "test_frames", "best_epoch"]


def write_tables(states: dict, prof: dict, suffix: str, command: str) -> None:
    rooms, models = prof["rooms"], prof["models"]
    with (RESULTS / f"orientation_table{suffix}.csv").open("w", newline="") as f:
        w = csv.writer(f)
        header = [*ROW_KEYS, *COUNT_KEYS, "labelled_frames", "paper_median_deg"]
        w.writerow(["data", "model", "room", *header])
        for room, state in sorted(states.items()):
            for key, r, labelled in all_rows(state):
                data, model = key.split("|")
                paper = paper_median(data, model, room)
                counts = [r.get(k, "") for k in COUNT_KEYS]
                values = [*(r[k] for k in ROW_KEYS), *counts, labelled, paper or ""]
                w.writerow([data, model, room, *values])
    lines = [
        f"Made by `{command}`. Each cell: median error on the test minutes against the "
        "box-to-box labels (the paper's metric) / against the true heading, in degrees; "
        "the 90th percentile against the true heading (p90); "
        "the share of errors above 90 degrees against the true heading; training minutes "
        f"on 2 CPU cores ({prof['timing']}); the paper's median in brackets.",
        "",
    ]
    if prof["minutes"] < 45.0:
        lines[-1:-1] = [
            "",
            f"This profile checks the pipeline: {prof['minutes']:g}-minute wanders and "
            f"{prof['epochs']['full']} epochs, so its errors are not comparable with the "
            "paper's, which come from 45-minute wanders.",
        ]
    for data in ("full", "scarce"):
        lines += [
            f"**{data} data**",
            "",
            "| model | " + " | ".join(rooms) + " |",
            "|---" * (len(rooms) + 1) + "|",
        ]
        for model in models:
            cells = []
            for room in rooms:
                state = states.get(room)
                r = find_row(state, f"{data}|{model}") if state else None
                paper = paper_median(data, model, room)
                p = f" ({paper:.2f})" if paper else ""
                mark = " †" if r and "labelled_frames" in r else ""
                cells.append(
                    f"{r['median_deg_labels']:.2f} / {r['median_deg_true']:.2f}, "
                    f"p90 {r['p90_deg_true']:.1f}, flips {100 * r['flip_rate_true']:.1f} %, "
                    f"{r['train_min']:.1f} min{p}{mark}"
                    if r
                    else f"not run{p}"
                )
            lines.append(f"| {model} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += earlier_recording_notes(states)
    (RESULTS / f"orientation_table{suffix}.md").write_text("\n".join(lines))


def earlier_recording_notes(states: dict) -> list[str]:
    """Footnotes for cells (†) trained on an earlier recording of the room's seeded wander."""
    notes = []
    for room, state in states.items():
        for earlier in state.get("earlier_rows", []):
            if not set(earlier["rows"]) - set(state["rows"]):
                continue  # every one of its rows was trained again on this recording
            notes.append(
                f"† {room}: trained on an earlier recording of the same seeded wander, which "
                f"labelled {earlier['labelled_frames']} frames (this one: "
                f"{state['labelled_frames']}); the test minutes differ as much."
            )
    return [*notes, ""] if notes else []


def meets_bars(rows: dict) -> dict[str, bool] | None:
    full, scarce = rows.get(f"full|{DEFAULT_MODEL}"), rows.get(f"scarce|{DEFAULT_MODEL}")
    if full is None or scarce is None:
        return None
    return {
        "full_labels": full["median_deg_labels"] <= BARS["full_labels_deg"],
        "scarce_labels": scarce["median_deg_labels"] <= BARS["scarce_labels_deg"],
        "full_true": full["median_deg_true"] <= BARS["true_deg"],
        "full_flips": full["flip_rate_true"] < BARS["flip_rate"],
    }


def summary(states: dict, prof: dict, profile: str) -> dict:
    rooms = {}
    for room in prof["rooms"]:
        state = states.get(room)
        if state is None:
            continue
        rows = {f"{d}|{DEFAULT_MODEL}": find_row(state, f"{d}|{DEFAULT_MODEL}") for d in DATA}
        rows = {k: r for k, r in rows.items() if r is not None}
        wander = state["wander"]
        rooms[room] = {
            data: issue_figures(rows.get(f"{data}|{DEFAULT_MODEL}")) for data in ("full", "scarce")
        } | {
            "default_full": rows.get(f"full|{DEFAULT_MODEL}"),
            "default_scarce": rows.get(f"scarce|{DEFAULT_MODEL}"),
            "bars": meets_bars(rows),
            "wander": wander,
            "wander_inside": wander["max_outside_m"] <= wander["robot_size_m"],
            "never_blind_driving": wander["max_blind_driving_s"]
            <= wander["blind_timeout_s"] + 1.0 / 5.0 + 1e-6,
            "wander_wall_s": state.get("wander_wall_s"),
            "labelled_frames": state.get("labelled_frames"),
        }
    wanders = [states[room]["wander"] for room in rooms]
    wander = {
        "max_outside_m": max((w["max_outside_m"] for w in wanders), default=None),
        "max_blind_s": max((w["max_blind_driving_s"] for w in wanders), default=None),
        "minutes": min((w["minutes"] for w in wanders), default=None),  # each room's wander
    }
    return {
        "profile": profile,
        "default_model": DEFAULT_MODEL,
        "bars": BARS,
        "rooms": rooms,
        "wander": wander,
    }


def issue_figures(row: dict | None) -> dict | None:
    """The default model's figures under the keys the results file promises."""
    if row is None:
        return None
    keys = ["median_deg_labels", "median_deg_true", "p90_deg_true", "train_min"]
    return {k: row[k] for k in keys} | {"flip_rate": row["flip_rate_true"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=list(PROFILES), default="quick")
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
    parser.add_argument("--workers", type=int, default=1, help="DataLoader workers per room")
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient"))
    parser.add_argument("--detector-work", type=Path, default=Path("runs/bench_detector"))
    parser.add_argument(
        "--report-only", action="store_true", help="rewrite the tables from the cached rows"
    )
    args = parser.parse_args()
    prof = PROFILES[args.profile]
    rooms = args.rooms or prof["rooms"]
    models = args.models or prof["models"]
    for name in [*rooms, *models]:
        if name not in prof["rooms"] and name not in MODELS:
            raise SystemExit(f"unknown room or model {name!r}")
    suffix = suffix_of(args.profile)
    out = RESULTS / f"orientation{suffix}.json"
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
        state = room_state(args.work / args.profile / room / "rows.json", room, args.profile)
        if state.get("wander") is not None:
            states[room] = state
    command = f"python benchmarks/orientation.py --profile {args.profile} --fps {args.fps:g}"
    write_tables(states, prof, suffix, command)
    result = summary(states, prof, args.profile) | {"wall_s_this_run": wall_s}
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

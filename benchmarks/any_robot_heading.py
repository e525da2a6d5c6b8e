"""Heading labels and heading error of robots of other shapes and sizes (issue 27, item 2).

The parts of benchmarks/any_robot.py that follow its detector: in the same deployment
folder, a geofenced wander on that detector (the simulated operator draws the fence),
its box-to-box labels counted per 30-degree sector of image heading and per third of the
apparent sizes, and the heading network trained with the deployment's defaults and
scored on the wander's last minutes against the truth, per sector of the true heading.

Beside the default labels, the same recording is labelled as Table I's were (8 px in
exactly 1 s): the counts and the labels' own error against the truth show what the
relative threshold adds. Steering is compared where --compare-steering asks for a
second wander with `wander.steer_to_coverage` off. The trials part follows the room's U
of benchmarks/trials.py 8 times on the deployment's detector and heading model.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, copy_spins_and_detector
from benchmarks.orientation import wander_step
from benchmarks.trials import assemble_trial_deployment, load_runs, run_trials, stats
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.detect.steps import WINDOW_ONNX_FILE, export_window_model
from camservo.errors import CamservoError
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig, OrientTrainConfig
from camservo.orient.labels import N_SECTORS, LabelCoverage, label_coverage, sector_of
from camservo.orient.metrics import error_summary
from camservo.orient.steps import (
    OrientationLabels,
    label_orientation,
    read_wander_track,
    train_orientation_step,
)
from camservo.sim.scoring import held_out_estimates

# Table I's labels: a fixed 8 px of motion in exactly one second.
FIXED_LABELS = OrientLabelConfig(min_move_px=8.0, min_move_box=0.0, max_interval_s=1.0)
MODEL = "default"
TRIAL_MODE = "compensated"  # the follow step's defaults
MIN_SECTOR_TEST_FRAMES = 10  # a sector's median over fewer frames is reported, not judged


def wander_config(cfg: DeploymentConfig, prof: dict, steer: bool = True) -> DeploymentConfig:
    camera = cfg.sim.camera.model_copy(update={"fps": prof["wander_fps"]})
    wander = cfg.wander.model_copy(
        update={"minutes": prof["wander_minutes"], "steer_to_coverage": steer}
    )
    orient = OrientTrainConfig.model_validate(cfg.orient.model_dump() | prof.get("orient", {}))
    return cfg.model_copy(
        update={
            "sim": cfg.sim.model_copy(update={"camera": camera}),
            "wander": wander,
            "orient": orient,
        }
    )


def _labels_vs_truth(labels, true_phi: np.ndarray, cover: LabelCoverage | None = None) -> dict:
    idx = labels.labelled
    cover = cover or label_coverage(labels.phi_rad, labels.boxes_xyxy_px)
    error = error_summary(labels.phi_rad[idx], true_phi[idx])["median_deg"]
    return {
        "labelled": int(idx.size),
        "min_labels_per_sector": cover.fewest[0],
        "labels_per_sector": cover.per_sector,
        "band_labelled": cover.band_labelled,
        "label_median_deg_true": round(error, 2),
    }


def _wander(deploy, cfg: DeploymentConfig) -> float:
    deploy.save_config(cfg)
    if not (deploy.detector_dir / WINDOW_ONNX_FILE).exists():
        export_window_model(deploy)
    if deploy.wander_recording.exists():
        return float("nan")
    t0 = time.monotonic()
    wander_step(deploy, cfg.wander.minutes)
    return time.monotonic() - t0


def heading_labels(root: Path, cfg: DeploymentConfig, prof: dict, steer: bool = True) -> dict:
    """The wander (once; kept in root) and its labels, default and fixed, against the truth."""
    deploy = open_deployment(root)
    wcfg = wander_config(cfg, prof, steer)
    wander_s = _wander(deploy, wcfg)
    track = read_wander_track(deploy)
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])
    labels = label_orientation(deploy, wcfg.orient_labels, track)
    cover = label_coverage(labels.phi_rad, labels.boxes_xyxy_px)
    default = _labels_vs_truth(labels, true_phi, cover)
    fixed = _labels_vs_truth(track.labels(FIXED_LABELS), true_phi)
    return {
        "wander_minutes": round(float(track.times_s[-1] - track.times_s[0]) / 60.0, 2),
        "wander_steer_to_coverage": steer,
        "wander_s": round(wander_s, 1),
        "wander_frames": len(track.times_s),
        "detected_share": round(float(np.isfinite(track.boxes_xyxy_px[:, 0]).mean()), 4),
        "min_labels_per_sector": default["min_labels_per_sector"],
        "labels": default,
        "band_detected": cover.band_detected,
        "fixed_8px_labels": fixed,
    }


def sector_medians(true_phi: np.ndarray, phi_hat: np.ndarray) -> tuple[list, list]:
    """Per 30-degree sector of the true heading: median error (deg, None if empty), count."""
    sectors = sector_of(true_phi)
    medians, counts = [], []
    for k in range(N_SECTORS):
        sel = sectors == k
        counts.append(int(sel.sum()))
        medians.append(
            round(error_summary(phi_hat[sel], true_phi[sel])["median_deg"], 2)
            if sel.any()
            else None
        )
    return medians, counts


def heading(root: Path, cfg: DeploymentConfig, prof: dict, balance: bool = True) -> dict:
    """The default heading network on the deployment's labels, per sector of the truth."""
    deploy = open_deployment(root)
    orient: OrientTrainConfig = wander_config(cfg, prof).orient
    orient = orient.model_copy(update={"balance_sectors": balance})
    name = MODEL if balance else f"{MODEL}_unbalanced"
    t0 = time.monotonic()
    metrics = train_orientation_step(deploy, orient, name)
    train_s = time.monotonic() - t0
    labels = OrientationLabels.load(deploy.orientation_labels)
    held = held_out_estimates(deploy, Path(metrics["checkpoint"]), orient, labels)
    medians, counts = sector_medians(held.true_phi_rad, held.phi_hat_rad)
    judged = [m for m, c in zip(medians, counts, strict=True) if c >= MIN_SECTOR_TEST_FRAMES]
    prefix = "" if balance else "unbalanced_"
    return {
        f"{prefix}median_deg_true": round(
            error_summary(held.phi_hat_rad, held.true_phi_rad)["median_deg"], 2
        ),
        f"{prefix}median_deg_labels": round(metrics["test_vs_labels"]["median_deg"], 2),
        f"{prefix}max_sector_median_deg_true": max(judged) if judged else None,
        f"{prefix}sector_median_deg_true": medians,
        f"{prefix}train_s": round(train_s, 1),
        "sector_test_frames": counts,
        "test_frames": int(metrics["test_frames"]),
        "train_frames": int(metrics["train_frames"]),
    }


def robot_trials(root: Path, room: str, prof: dict) -> dict:
    """The trials' U in the room (benchmarks/trials.py, compensated) on the deployment's
    detector and default heading model, beside the turtlebot2's committed figure."""
    target = root.with_name(root.name + "_trials")
    fps, runs = prof["trial_fps"], prof["trial_runs"]
    deploy = assemble_trial_deployment(root, root / "orient" / MODEL, target, fps)
    try:
        run_trials(deploy, room, [TRIAL_MODE], runs, prof["trial_max_run_s"])
    except CamservoError as err:
        # The simulated operator reads the path off the detector's boxes at the taped
        # corners: a detector that misses the robot there leaves no path to follow, and
        # no run starts. That is the robot's result, not the benchmark's failure.
        print(f"{root.name}: no trial ran: {err}", flush=True)
        return {"trials_runs": runs, "trials_completed": 0, "trials_fault": str(err)}
    st = stats(load_runs(target.parent, target.name, TRIAL_MODE, runs))
    committed = RESULTS / "trials.json"
    rooms = json.loads(committed.read_text())["rooms"] if committed.exists() else {}
    turtlebot2 = rooms.get(room, {}).get(TRIAL_MODE, {}).get("max_xte_m")
    return {
        "trials_runs": st["runs"],
        "trials_completed": st["completed"],
        "max_xte_m": round(st["max_xte_m"], 4),
        "trials_mean_xte_m": round(st["mean_xte_m"], 4),
        "turtlebot2_max_xte_m": None if turtlebot2 is None else round(turtlebot2, 4),
    }


def steering_comparison(root: Path, cfg: DeploymentConfig, prof: dict) -> dict:
    """A second wander from the same start with steering off, in a copy of the deployment."""
    other = root.with_name(root.name + "_unsteered")
    if not other.exists():
        copy_spins_and_detector(root, open_deployment(other, create=True))
        shutil.copy(root / "deployment.yaml", other / "deployment.yaml")
    row = heading_labels(other, cfg, prof, steer=False)
    return {
        "unsteered_min_labels_per_sector": row["min_labels_per_sector"],
        "unsteered_labels": row["labels"],
    }
